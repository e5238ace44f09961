"""timeline.csv (flight outputs only: live and replay write the same bytes) and truth_errors.csv.

Floats are written with `repr`, the shortest text that round-trips the double exactly. `t_utc` is
the record's TDB epoch as UTC ISO 8601 with milliseconds (ERFA's leap seconds, as astropy's).
`meas_pulsar` is the flight's index into the load document's pulsar list, `meas_pulsar_name` its
name (empty on a cycle without a measurement).
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime
from flightnav.status import MeasCode, names
from sim.formats.csv_text import csv_text
from sim.formats.deferred_writes import deferrable
from sim.formats.iso_epochs import utc_isot
from sim.truth.world import record_epochs_s


_AXES = ("x", "y", "z")
TIMELINE_COLUMNS = (
    ["cycle", "t_sec", "t_frac", "t_days", "t_utc"]
    + [f"r_{a}_m" for a in _AXES] + [f"v_{a}_mps" for a in _AXES]
    + ["clock_bias_m", "clock_drift_mps", "srp_scale"]
    + [f"sigma_r_{a}_m" for a in _AXES] + [f"sigma_v_{a}_mps" for a in _AXES]
    + ["sigma_clock_bias_m", "sigma_clock_drift_mps", "sigma_srp_scale"]
    + ["n_state", "status", "health", "target", "dwell_events", "dwell_overflow",
       "meas_code", "meas_reason", "meas_pulsar", "meas_pulsar_name",
       "meas_t_sec", "meas_t_frac", "meas_z_m",
       "meas_innov_m", "meas_innov_sigma_m", "meas_r_sigma_m", "meas_nis", "meas_model_age_s",
       "meas_toa_sigma_s", "meas_toa_status", "n_accepted", "n_rejected", "tdb_minus_tau_s"])


def timeline_rows(records: np.ndarray, t0: MissionTime, every_s: float) -> np.ndarray:
    """Indices of the records written to the timeline: every `every_s` and every dwell end."""
    if every_s <= 0:
        return np.arange(len(records))
    t_rel = (records["t_sec"] - t0.sec).astype(np.float64) + (records["t_frac"] - t0.frac)
    k = np.round(t_rel / every_s)
    on_grid = np.abs(t_rel - k * every_s) < 1e-3
    return np.flatnonzero(on_grid | (records["meas_code"] != MeasCode.NONE))


def _utc_iso(records: np.ndarray) -> list[str]:
    if len(records) == 0:
        return []

    t = MissionTime(np.asarray(records["t_sec"]), np.asarray(records["t_frac"]))
    return utc_isot(t, precision=3)        # mission_to_utc_iso's text, without astropy


def pulsar_name_of(indices, pulsar_names) -> list[str]:
    """The name of each flight pulsar index (`pulsar_names`: the load document's list), "" for
    -1 (no measurement)."""
    names_ = list(pulsar_names)
    return [names_[i] if 0 <= i < len(names_) else "" if i < 0 else f"index_{i}"
            for i in np.asarray(indices, np.int64).tolist()]


@deferrable
def write_timeline(path, records: np.ndarray, t0: MissionTime, every_s: float,
                   pulsar_names=()) -> int:
    """Write the navigation-solution timeline CSV; returns the number of rows.

    Built column by column (`tolist` gives Python floats and ints, whose `repr` is the same text
    as per-record access gave, 5x faster)."""
    rows = timeline_rows(records, t0, every_s)
    rec = records[rows]
    t_rel = ((rec["t_sec"] - t0.sec).astype(np.float64)
             + (rec["t_frac"].astype(np.float64) - float(t0.frac)))
    reason_names = names(MeasCode)
    reasons = [reason_names.get(c, "unknown") for c in rec["meas_code"].tolist()]
    ints = lambda name: list(map(str, rec[name].astype(np.int64).tolist()))  # noqa: E731
    floats = lambda values: list(map(repr, np.asarray(values, np.float64).tolist()))  # noqa: E731
    cols = [ints("cycle"), ints("t_sec"), floats(rec["t_frac"]), floats(t_rel / DAY_S),
            _utc_iso(rec)]
    cols += [floats(rec["x"][:, j]) for j in range(rec["x"].shape[1])]
    cols += [floats(rec["sigma"][:, j]) for j in range(rec["sigma"].shape[1])]
    cols += [ints(n) for n in ("n_state", "status", "health", "target", "dwell_events",
                               "dwell_overflow", "meas_code")]
    text_columns = {len(cols), len(cols) + 2}          # the reason and pulsar names
    cols += [reasons, ints("meas_pulsar"), pulsar_name_of(rec["meas_pulsar"], pulsar_names),
             ints("meas_t_sec")]
    cols += [floats(rec[n]) for n in ("meas_t_frac", "meas_z_m", "meas_innov_m",
                                      "meas_innov_sigma_m", "meas_r_sigma_m", "meas_nis",
                                      "meas_model_age_s", "meas_toa_sigma_s")]
    cols += [ints("meas_toa_status"), ints("n_accepted"), ints("n_rejected"),
             floats(rec["tdb_minus_tau_s"])]
    numbers = [j for j in range(len(cols)) if j not in text_columns]
    with open(path, "w", encoding="ascii", newline="") as fh:
        fh.write(csv_text(TIMELINE_COLUMNS, cols, unquoted=numbers))
    return len(rows)


@deferrable
def write_truth_errors(path, records: np.ndarray, t0: MissionTime, errors: np.ndarray,
                       nees: np.ndarray, every_s: float) -> None:
    """truth_errors.csv: truth - estimate and NEES on the timeline's rows."""
    rows = timeline_rows(records, t0, every_s)
    t0_s = float(t0.sec) + float(t0.frac)
    t_days = (record_epochs_s(records) - t0_s) / DAY_S
    # column by column, as write_timeline: `tolist` gives Python floats and ints, whose `repr`
    # is the text per-row access wrote (the shortest that round-trips the double)
    err = np.asarray(errors, np.float64)[rows]
    cols = [list(map(str, records["cycle"][rows].astype(np.int64).tolist())),
            list(map(repr, t_days[rows].tolist()))]
    cols += [list(map(repr, err[:, j].tolist())) for j in range(err.shape[1])]
    cols += [list(map(repr, np.asarray(nees, np.float64)[rows].tolist()))]
    header = (["cycle", "t_days"] + [f"err_r_{a}_m" for a in _AXES]
              + [f"err_v_{a}_mps" for a in _AXES]
              + ["err_clock_bias_m", "err_clock_drift_mps", "err_srp_scale", "nees"])
    with open(path, "w", encoding="ascii", newline="") as fh:
        fh.write(csv_text(header, cols, unquoted=range(len(cols))))
