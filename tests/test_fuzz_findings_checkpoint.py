"""Fuzz findings, checkpoints (benchmarks/fuzzing/checkpoint.py): values behind a valid CRC
that the contents check let through, or that made restore raise (an exception out of flight
code: `int(inf)` in the schedule), and valid states it must keep restoring.

Each case edits one value of a real checkpoint's JSON payload and reseals it (header length
and CRC32 computed here, the layout of docs/interfaces.md). Where each expectation comes from:
- counters and cycle counts are integers (a float, inf or a boolean is no count; the flight's
  own invariant), the per-cycle ones int32 in the navigation record;
- |r| from the SSB between 1e6 m and 1000 AU, |v| below 618 km/s (the solar escape speed at
  the Sun's surface): physical bounds of any mission state;
- P symmetric per pair (|P_ij - P_ji| <= 1e-9 sqrt(P_ii P_jj)): a covariance by definition;
- nis is y^2/S (>= 0 or NaN before the first measurement); |TDB - tau| < 1e3 s (its rate is
  ~1.6e-8: 5 s over ten years);
- the schedule's mode is DWELL/SLEW/IDLE; timing-table epochs finite, f0 > 0, the red-noise
  level q >= 0 (a variance rate).
"""

from __future__ import annotations


import numpy as np
import pytest

from flightnav.status import CheckpointStatus
from sim.ground.flight_load import make_navigator
from conftest import NoEvents  # the suite's event source that delivers nothing

from checkpoint_edits import edited, stepped_blob
INF = float("inf")




def _top(key, value):
    def edit(s):
        s[key] = value
    return edit


def _in(part, key, value, i=None):
    def edit(s):
        if i is None:
            s[part][key] = value
        else:
            s[part][key][i] = value
    return edit


def _x(i, value):
    def edit(s):
        s["x"][i] = value
    return edit


def _p_pair(s):
    n = int(round(len(s["P"]) ** 0.5))
    P = np.array(s["P"]).reshape(n, n)
    P[3, 4] += 1e-6 * np.sqrt(P[3, 3] * P[4, 4])    # tiny next to P_00, large for this pair
    s["P"] = P.reshape(-1).tolist()


REFUSED = {
    # tracebacks before: OverflowError out of int(inf)
    "n_bad_events_inf": _top("n_bad_events", INF),
    "schedule_rr_-inf": _in("schedule", "rr", -INF),
    "schedule_dwell_cycle_inf": _in("schedule", "dwell_cycle", INF),
    "n_unexpected_events_huge_int": _top("n_unexpected_events", 10**400),
    # silently restored before
    "red_noise_q_inf": _in("timing", "red_noise_q", INF, 0),
    "red_noise_q_negative": _in("timing", "red_noise_q", -5, 0),
    "f0_zero": _in("timing", "f0_hz", 0, 0),
    "valid_from_nan": _in("timing", "valid_from_s", float("nan"), 0),
    "valid_until_nan": _in("timing", "valid_until_s", float("nan"), 0),
    "schedule_left_tiny_float": _in("schedule", "left", 1e-300),
    "schedule_mode_7": _in("schedule", "mode", 7),
    "schedule_dwell_start_negative": _in("schedule", "dwell_start_k", -1),
    "r_inside_sun": lambda s: s.update(x=[1.0, 0.0, 0.0] + s["x"][3:]),
    "v_above_escape": _x(4, 1e6),
    "x_boolean": _x(6, True),
    "P_pair_asymmetric": _p_pair,
    "nis_negative": _top("nis", -5),
    "tdb_tau_large": _top("tdb_minus_tau_s", 1e4),
    "log_total_negative": _top("log_total", -1),
    "n_bad_events_float": _top("n_bad_events", 0.5),
    # restored before, found by the adversarial review: a window ending before it begins, a NaN
    # upload covariance, a suspect mark that is no flag, a negative upload sequence, a dwell
    # begun after now
    "valid_from_after_until": lambda s: s["timing"]["valid_from_s"].__setitem__(
        0, s["timing"]["valid_until_s"][0] + 1e20),
    "cov_nan": lambda s: s["timing"].update(cov=_nan_like(s["timing"]["cov"])),
    "suspect_99": _in("timing", "suspect", 99, 0),
    "seq_negative": _in("timing", "seq", -7),
    "dwell_start_after_now": lambda s: s["schedule"].update(dwell_start_k=s["k"] + 10**6),
}


def _nan_like(v):
    return [_nan_like(x) for x in v] if isinstance(v, list) else float("nan")


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_impossible_values_are_refused_by_status(short_load_doc, name):
    blob = edited(stepped_blob(short_load_doc), REFUSED[name])
    fresh = make_navigator(short_load_doc)
    x0 = fresh.ekf.x.copy()
    assert fresh.restore(blob) == CheckpointStatus.BAD_CONTENTS     # not raised, not OK
    assert fresh.n_restores == 0 and np.array_equal(fresh.ekf.x, x0)


VALID = {
    "event_counter_large": _top("n_bad_events", 2**40),       # an int64 count
    "nis_large": _top("nis", 10**30),                          # an int in JSON, a finite NIS
    "valid_until_inf": _in("timing", "valid_until_s", INF, 0),  # an open-ended window
    "r_far": lambda s: s.update(x=[100 * 1.496e11, 0.0, 0.0] + s["x"][3:]),
}


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_states_are_restored_and_step(short_load_doc, name):
    blob = edited(stepped_blob(short_load_doc), VALID[name])
    nav = make_navigator(short_load_doc)
    assert nav.restore(blob) == CheckpointStatus.OK
    rec = nav.step(NoEvents())
    assert np.all(np.isfinite(rec["x"]))
