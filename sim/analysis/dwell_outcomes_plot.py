"""Figure of a run's dwells per pulsar over time: accepted (detected or tracked) and refused by
reason (the outcome names of `sim.analysis.dwell_outcomes`), one row per pulsar."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flightnav.status import MeasCode
from sim.analysis.dwell_outcomes import outcome_name
from sim.analysis.figure_worker import drawable_in_worker
from sim.analysis.plots import agg_pyplot, save_png

# accepted outcomes first and in fixed colours; refusals take the next colours of the cycle
_FIXED = {"accepted": ("tab:green", "o"), "tracked": ("tab:blue", "s")}
_REFUSAL_COLOURS = ("tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray",
                    "tab:olive", "tab:cyan", "black")


@drawable_in_worker
def dwell_outcomes_figure(path, t_days, records, pulsar_names, title: str = "") -> Path:
    """One row per pulsar, a marker per dwell end at its epoch (days), coloured by outcome."""
    plt = agg_pyplot()
    ends = np.flatnonzero(records["meas_code"] != MeasCode.NONE)
    kinds = np.array([outcome_name(records["meas_code"][k], records["meas_toa_status"][k])
                      for k in ends], dtype=object)
    refusals = sorted(set(kinds) - set(_FIXED))
    style = dict(_FIXED)
    for j, kind in enumerate(refusals):
        style[kind] = (_REFUSAL_COLOURS[j % len(_REFUSAL_COLOURS)], "x")
    fig, ax = plt.subplots(figsize=(10, 1.0 + 0.9 * len(pulsar_names)))
    pulsar = records["meas_pulsar"][ends]
    t = np.asarray(t_days)[ends]
    for kind in [*_FIXED, *refusals]:
        sel = kinds == kind
        if not np.any(sel):
            continue
        colour, marker = style[kind]
        # accepted on the pulsar's line, refusals just below it
        dy = 0.0 if kind in _FIXED else -0.25
        ax.scatter(t[sel], pulsar[sel] + dy, s=14, color=colour, marker=marker,
                   label=f"{kind} ({int(sel.sum())})")
    ax.set_yticks(range(len(pulsar_names)), pulsar_names)
    ax.set_ylim(-0.6, len(pulsar_names) - 0.5)
    ax.invert_yaxis()
    ax.set_xlabel("days since start")
    ax.set_title(f"{title} dwell outcomes per pulsar")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    fig.tight_layout()
    path = Path(path)
    save_png(fig, path)                    # dpi 110, as the other figures
    plt.close(fig)
    return path
