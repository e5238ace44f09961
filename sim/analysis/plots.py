"""Plots of a run: estimation error per axis with the filter's +-3 sigma envelope, and the NIS.

Matplotlib with the non-interactive Agg backend (no display needed); one PNG per figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.analysis.date_axis import as_datetime64
from sim.analysis.figure_worker import drawable_in_worker
from sim.analysis.plot_envelope import envelope_indices


def agg_pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (files only, no display)."""
    # lazy: pyplot costs ~0.4 s at start-up and runs with --no-plots never draw; the Agg backend
    # must be chosen before pyplot is imported
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def y_scale(error, sigma):
    """(limit, symlog linear threshold or None) for one error panel, or None without a finite sigma.

    The start-up transient can be 100x the cruise's steady state (velocity: m/s at launch, mm/s
    after day 100): on a linear axis the months that matter are a flat line. When the whole run's
    envelope exceeds 5x the one over its second half, the axis turns symmetric-log with its linear
    part sized to the second half, so that both are read; otherwise it stays linear.
    """
    error = np.asarray(error, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    finite = np.isfinite(sigma) & np.isfinite(error)
    if not np.any(finite):
        return None
    e, s = np.abs(error[finite]), 3.0 * sigma[finite]
    half = len(e) // 2
    whole = max(float(np.max(e)), float(np.max(s))) * 1.3
    if len(e) < 20 or whole <= 0:
        return (whole, None) if whole > 0 else None
    rest = max(float(np.max(e[half:])), float(np.max(s[half:]))) * 1.3
    if rest > 0 and whole > 5.0 * rest:
        return whole, rest
    return whole, None


FIG_WIDTH_IN = 9.0
DPI = 110
# a fixed layout (inches) instead of tight_layout (a third of a figure's time, measured): room
# for two-line y labels and symlog ticks on the left, the title on top, dates below
LEFT_IN, RIGHT_IN, TOP_IN, BOTTOM_IN = 0.9, 0.15, 0.3, 0.55
PANEL_GAP = 0.12                           # between panels, in panel heights
NIS_HEIGHT_IN = 3.4


def _fixed_layout(fig, width_in: float, height_in: float) -> None:
    fig.subplots_adjust(left=LEFT_IN / width_in, right=1.0 - RIGHT_IN / width_in,
                        bottom=BOTTOM_IN / height_in, top=1.0 - TOP_IN / height_in,
                        hspace=PANEL_GAP)


def save_png(fig, path) -> None:
    # zlib level 3 instead of PIL's 6: the same pixels (PNG is lossless), 40 % less encoding
    # time for files 15 % larger (measured on a run's figures)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 3})


def _title(ax, text: str) -> None:
    # at a fixed height: matplotlib's automatic one measures every tick label at each draw
    # (for a top axis the plots here never have); 1.0 plus the default pad is where it lands
    ax.set_title(text, y=1.0)


def _x_values(t_days, dates) -> np.ndarray:
    """The x coordinates: days, or matplotlib date numbers converted once (matplotlib converts
    a datetime array at every draw and limit update otherwise)."""
    if dates is None:
        return np.asarray(t_days, np.float64)
    import matplotlib.dates as mdates  # lazy: with pyplot (agg_pyplot)

    return np.asarray(mdates.date2num(np.asarray(dates)), np.float64)


@drawable_in_worker
def error_figure(path, t_days, error, sigma, labels, unit: str, title: str,
                 dates=None) -> Path:
    """One panel per component: error (truth - estimate) and +-3 sigma; against `dates`
    (datetimes, UTC: calendar dates on the axis, days since start on top) when given.

    Lines with more samples than pixel columns are drawn from their per-column envelope
    (`sim.analysis.plot_envelope`: the same pixels, spikes kept).

    Parameters
    ----------
    t_days : array (N,)
    error, sigma : array (N, k)
        In the plotted unit.
    labels : sequence of k str
    """
    plt = agg_pyplot()
    t = _x_values(t_days, dates)
    error = np.asarray(error).reshape(len(t), -1)
    sigma = np.asarray(sigma).reshape(len(t), -1)
    k = error.shape[1]
    height_in = 2.2 * k + 0.6
    fig, axes = plt.subplots(k, 1, figsize=(FIG_WIDTH_IN, height_in), sharex=True,
                             squeeze=False)
    _fixed_layout(fig, FIG_WIDTH_IN, height_in)
    columns = int(FIG_WIDTH_IN * DPI)
    for j in range(k):
        ax = axes[j, 0]
        i_s = envelope_indices(t, sigma[:, j], columns)
        ax.fill_between(t[i_s], -3 * sigma[i_s, j], 3 * sigma[i_s, j], color="tab:blue",
                        alpha=0.18, lw=0, label="±3σ (filter)")
        i_e = envelope_indices(t, error[:, j], columns)
        ax.plot(t[i_e], error[i_e, j], color="tab:red", lw=0.8, label="error (truth − estimate)")
        ax.set_ylabel(f"{labels[j]} [{unit}]")
        ax.grid(alpha=0.3)
        scale = y_scale(error[:, j], sigma[:, j])
        if scale is not None:
            lim, linthresh = scale
            if linthresh is not None:
                from matplotlib.ticker import FuncFormatter  # lazy: with pyplot, above

                ax.set_yscale("symlog", linthresh=linthresh, linscale=2.0)
                ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                ax.set_ylabel(f"{labels[j]} [{unit}]\nlinear within ±{linthresh:.2g}")
            ax.set_ylim(-lim, lim)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    _title(axes[0, 0], title)
    _time_axis(axes[-1, 0], dates)
    path = Path(path)
    save_png(fig, path)
    plt.close(fig)
    return path


def _time_axis(ax, dates) -> None:
    if dates is None:
        ax.set_xlabel("time since start [days]")
    else:
        from sim.analysis.date_axis import dates_on_axis  # lazy: with pyplot, above

        dates_on_axis(ax)


@drawable_in_worker
def nis_figure(path, t_days, nis, accepted, bounds=None, gate=None, title="NIS",
               dates=None) -> Path:
    """NIS of every processed dwell: accepted (dots), rejected (crosses), chi-square(1) lines;
    against `dates` (datetimes, UTC) when given."""
    plt = agg_pyplot()
    t = _x_values(t_days, dates)
    nis = np.asarray(nis)
    acc = np.asarray(accepted, dtype=bool)
    fig, ax = plt.subplots(figsize=(FIG_WIDTH_IN, NIS_HEIGHT_IN))
    _fixed_layout(fig, FIG_WIDTH_IN, NIS_HEIGHT_IN)
    ax.semilogy(t[acc], nis[acc], ".", ms=4, color="tab:blue", label="accepted")
    if np.any(~acc):
        ax.semilogy(t[~acc], np.maximum(nis[~acc], 1e-6), "x", ms=5, color="tab:red",
                    label="rejected")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="E[NIS] = 1")
    if bounds is not None:
        ax.axhspan(bounds[0], bounds[1], color="tab:green", alpha=0.2,
                   label="95% interval of the mean")
    if gate is not None:
        ax.axhline(gate, color="tab:red", lw=0.8, ls=":", label="gate")
    _title(ax, f"{title}: mean of accepted = {np.mean(nis[acc]):.2f} over {acc.sum()}"
           if np.any(acc) else title)
    _time_axis(ax, dates)
    ax.set_ylabel("y² / S")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    path = Path(path)
    save_png(fig, path)
    plt.close(fig)
    return path


def run_figures(out_dir, t_days, pos_err_km, pos_sigma_km, vel_err_mps, vel_sigma_mps,
                clock_err_us, clock_sigma_us, meas_t_days, meas_nis, meas_accepted,
                nis_bounds=None, gate=None, title="", dates=None, meas_dates=None) -> list[Path]:
    """The standard set for `xnav run`: position, velocity, clock error and NIS (against
    `dates`, `meas_dates` when given: datetimes UTC of the records and of the dwells)."""
    out = Path(out_dir)
    axes3 = ("x", "y", "z")
    dates, meas_dates = (None if d is None else as_datetime64(d) for d in (dates, meas_dates))
    return [
        error_figure(out / "position_error.png", t_days, pos_err_km, pos_sigma_km,
                     [f"r_{a}" for a in axes3], "km", f"{title} position error (ICRF)", dates),
        # mm/s: the cruise's velocity errors are a few mm/s, their start-up m/s
        error_figure(out / "velocity_error.png", t_days, np.asarray(vel_err_mps) * 1e3,
                     np.asarray(vel_sigma_mps) * 1e3, [f"v_{a}" for a in axes3], "mm/s",
                     f"{title} velocity error (ICRF)", dates),
        error_figure(out / "clock_error.png", t_days, clock_err_us, clock_sigma_us,
                     ["bias"], "µs", f"{title} clock bias error", dates),
        nis_figure(out / "nis.png", meas_t_days, meas_nis, meas_accepted, nis_bounds, gate,
                   title=f"{title} NIS", dates=meas_dates),
    ]
