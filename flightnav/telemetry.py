"""The navigation-solution record of one cycle (`interfaces.NAV_SOLUTION_DTYPE`), from the
executive's state: the 8/9 navigation states and their marginal covariance, status bits,
health, the schedule's target, the dwell's counts and the measurement fields."""

from __future__ import annotations

import numpy as np

from flightnav import interfaces as itf
from flightnav.status import MeasCode


def copy_record(rec) -> np.ndarray:
    """A copy of a 0-d record, the same bytes: the element assignment of a whole structured
    value (one copy of the item) instead of `ndarray.copy`, which goes field by field."""
    out = np.empty((), dtype=rec.dtype)
    out[()] = rec
    return out


def fill_record(rec, nav, k: int, status: int, meas_code: int, observing: bool) -> None:
    """Write cycle k's record into `rec` (0-d NAV_SOLUTION_DTYPE) from navigator `nav`."""
    n = nav.n_state
    t = nav.grid_epoch(nav.k_state)
    rec["cycle"] = k
    rec["t_sec"] = t.sec
    rec["t_frac"] = t.frac
    x = rec["x"]
    x[:n] = nav.ekf.x[:n]
    if n < itf.NAV_STATE_DIM:
        x[n:] = 0.0
        x[itf.IDX_SRP_SCALE] = nav.srp_scale_fixed
    P = rec["P"]
    if n < itf.NAV_STATE_DIM:
        P[:] = 0.0                    # with all states estimated the copy below writes every entry
    P[:n, :n] = nav.ekf.P[:n, :n]
    sigma = rec["sigma"]
    np.maximum(np.diagonal(P), 0.0, out=sigma)
    np.sqrt(sigma, out=sigma)
    rec["n_state"] = n
    rec["status"] = status
    rec["health"] = nav.health()
    rec["target"] = nav.schedule.target if observing else -1
    frame = nav.frame
    if meas_code != MeasCode.NONE:
        rec["dwell_events"] = nav.last_dwell_events
    else:
        rec["dwell_events"] = frame.n_events if observing else 0
    rec["dwell_overflow"] = frame.overflow if observing else 0
    rec["meas_code"] = meas_code
    if meas_code == MeasCode.NONE:
        itf.clear_measurement(rec)
    rec["n_accepted"] = nav.n_accepted
    rec["n_rejected"] = nav.n_rejected
    rec["tdb_minus_tau_s"] = nav.tdb_minus_tau.value_s
