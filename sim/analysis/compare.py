"""`xnav compare RUN_A RUN_B`: two run output folders side by side.

The summary figures in one table (A, B, B - A), and overlaid plots against calendar dates: the
position error norm (truth_errors.csv, with each run's 3-sigma from timeline.csv) and the NIS of
the accepted dwells (timeline.csv). Reads only what `xnav run` writes; a folder without its
summary.json is refused by name.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ephemeris.errors import InputError, InputFileMissing

# (summary key, label, scale, unit) of the table, in order
ROWS = (("days", "days", 1.0, "d"), ("seed", "seed", 1.0, ""),
        ("measurements_accepted", "dwells accepted", 1.0, ""),
        ("pos_err_rms_km", "position error RMS", 1.0, "km"),
        # the RMS is over the run's second half: runs of different lengths differ in window
        ("pos_err_rms_after_days", "position RMS from day", 1.0, "d"),
        ("pos_err_max_km", "position error max", 1.0, "km"),
        ("vel_err_rms_mps", "velocity error RMS", 1e3, "mm/s"),
        ("clock_err_rms_us", "clock error RMS", 1.0, "us"),
        ("nees_mean", "NEES mean", 1.0, ""), ("nis_mean", "NIS mean", 1.0, ""))


def load_run(folder) -> dict:
    """summary.json, and the timeline's and truth errors' columns of the run in `folder`."""
    d = Path(folder)
    if not d.is_dir():
        raise InputFileMissing(f"{folder}: not a run output folder (no such directory)")
    try:
        summary = json.loads((d / "summary.json").read_text())
    except FileNotFoundError:
        raise InputFileMissing(f"{folder}: no summary.json (not an `xnav run` output "
                               "folder)") from None
    except ValueError as exc:
        raise InputError(f"{folder}/summary.json: not JSON ({exc})") from None
    if not isinstance(summary, dict):
        raise InputError(f"{folder}/summary.json: not a run summary (a JSON object)")
    run = {"name": f"{summary.get('scenario', d.name)} ({d.name})", "summary": summary,
           "folder": str(folder)}
    try:
        _load_columns(d, run)
    except (KeyError, ValueError) as exc:
        raise InputError(f"{folder}: timeline.csv / truth_errors.csv not as `xnav run` writes "
                         f"them ({type(exc).__name__}: {exc})") from None
    return run


def _load_columns(d: Path, run: dict) -> None:
    tl = _columns(d / "timeline.csv")
    run["t_utc"] = tl["t_utc"]
    run["t_days"] = np.array(tl["t_days"], float)
    run["sigma_r_m"] = np.linalg.norm(
        np.array([tl[f"sigma_r_{a}_m"] for a in "xyz"], float), axis=0)
    acc = np.array([r == "accepted" for r in tl["meas_reason"]], bool)
    run["nis_utc"] = [u for u, a in zip(tl["t_utc"], acc) if a]
    run["nis"] = np.array(tl["meas_nis"], float)[acc]
    te = d / "truth_errors.csv"
    if te.is_file():
        e = _columns(te)
        run["pos_err_m"] = np.linalg.norm(np.array([e[f"err_r_{a}_m"] for a in "xyz"], float),
                                          axis=0)
        if run["pos_err_m"].size != run["t_days"].size:
            raise ValueError(f"truth_errors.csv has {run['pos_err_m'].size} rows, timeline.csv "
                             f"{run['t_days'].size}")


def _columns(path) -> dict:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputFileMissing(f"{path}: missing (the run folder is incomplete)") from None
    if not rows:
        raise InputError(f"{path}: empty")
    header, body = rows[0], [r for r in rows[1:] if r]        # blank lines hold no row
    for n, r in enumerate(rows[1:], start=2):
        if r and len(r) != len(header):
            # a cell short or more: which column a value belongs to is not known
            raise InputError(f"{path}, line {n}: {len(r)} cells, the header has {len(header)}")
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


def table(a: dict, b: dict) -> list[tuple]:
    """(label, unit, A, B, B - A) of each figure both summaries hold (None where one lacks it)."""
    out = []
    for key, label, scale, unit in ROWS:
        va, vb = a["summary"].get(key), b["summary"].get(key)
        fa, fb = (_figure(run, key, v, scale) for run, v in ((a, va), (b, vb)))
        out.append((label, unit, fa, fb, None if fa is None or fb is None else fb - fa))
    return out


def _figure(run: dict, key: str, value, scale: float):
    if value is None:
        return None
    # a JSON number, as `xnav run` writes it: float() would also take true (1.0) and "1_000"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{run['folder']}/summary.json: {key} = {json.dumps(value)} is not a "
                         "number")
    return float(value) * scale


def format_table(a: dict, b: dict) -> str:
    def f(v):
        return f"{'-':>12}" if v is None else f"{v:12.4g}"

    worlds = world_kinds(a, b)
    lines = [f"A: {a['name']} ({worlds[0]} world)", f"B: {b['name']} ({worlds[1]} world)"]
    if worlds[0] != worlds[1]:
        lines.append("the two runs come from different worlds: their figures differ by the world "
                     "as well as by the change (summary.json `world`)")
    lines.append(f"{'':<24}{'A':>12}{'B':>12}{'B - A':>12}")
    for label, unit, fa, fb, d in table(a, b):
        lines.append(f"{label + (f' [{unit}]' if unit else ''):<24}{f(fa)}{f(fb)}{f(d)}")
    for tag, run in (("A", a), ("B", b)):
        flags = run["summary"].get("flags") or []
        if flags:
            lines.append(f"{tag} flags: {', '.join(flags)}")
    return "\n".join(lines)


def world_kinds(a: dict, b: dict) -> list[str]:
    """Each run's world, "realistic" or "idealised", from summary.json's `world` block
    ("unstated" for a run written before the block existed)."""
    kinds = []
    for run in (a, b):
        world = run["summary"].get("world")
        kind = world.get("kind") if isinstance(world, dict) else None
        kinds.append(kind if kind in ("realistic", "idealised") else "unstated")
    return kinds


def figures(out_dir, a: dict, b: dict) -> list[str]:
    """compare_position_error.png and compare_nis.png in `out_dir`."""
    from sim.analysis.date_axis import utc_datetimes
    from sim.analysis.plots import agg_pyplot

    plt = agg_pyplot()
    out = Path(out_dir)
    paths = []
    fig, ax = plt.subplots(figsize=(9, 4))
    for run, color in ((a, "tab:blue"), (b, "tab:red")):
        t = utc_datetimes(run["t_utc"])
        if "pos_err_m" in run:
            ax.semilogy(t, np.maximum(run["pos_err_m"] / 1e3, 1e-6), color=color, lw=0.9,
                        label=f"{run['name']}: |error|")
        ax.semilogy(t, 3 * run["sigma_r_m"] / 1e3, color=color, lw=0.8, ls="--",
                    label=f"{run['name']}: 3σ (filter)")
    paths.append(_finish(plt, fig, ax, "position error [km]", "position error, A and B",
                         out / "compare_position_error.png"))
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for run, color, mark in ((a, "tab:blue", "."), (b, "tab:red", "x")):
        ax.semilogy(utc_datetimes(run["nis_utc"]), run["nis"], mark, ms=4, color=color,
                    label=f"{run['name']}: mean {np.mean(run['nis']) if len(run['nis']) else float('nan'):.2f}"
                          f" over {len(run['nis'])}")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="E[NIS] = 1")
    paths.append(_finish(plt, fig, ax, "NIS y² / S (accepted)", "NIS, A and B",
                         out / "compare_nis.png"))
    return paths


def _finish(plt, fig, ax, ylabel: str, title: str, path) -> str:
    from sim.analysis.date_axis import dates_on_axis

    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper right")
    dates_on_axis(ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
