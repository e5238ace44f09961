"""The checkpoint's content checks, one bad value at a time, beside a good value at each bound.

Reference: `flightnav.checkpoint.contents_ok`'s docstring, which lists what a decoded state must
be to fly: x and P lists of numbers (no booleans), x finite with |r| in R_MIN_M .. R_MAX_M and
|v| below V_MAX_MPS, P finite, symmetric to SYMMETRY_RTOL, positive definite and each sigma
inside SIGMA_LIMITS / OTHER_SIGMA; nis NaN or finite >= 0, TDB - tau finite and below
TDB_TAU_MAX_S, the last accepted epoch finite between the grid's start and the state epoch;
the schedule's mode one of DWELL/SLEW/IDLE, its pulsar indices inside the table, its counters
non-negative integers; the fault monitor's lists one entry a pulsar. The checks are the
module's helpers that contents_ok chains with `and` (each is called directly here, so one
spoiled value is seen by exactly one check).
"""

import math

import numpy as np
import pytest

from flightnav import checkpoint as C
from flightnav.scheduler import MODE_DWELL, MODE_IDLE, MODE_SLEW

N = 9
SIG = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0, 10.0, 1e-3, 0.1])   # inside every limit


def _x():
    return [1.5e11, 0.0, 0.0, 3.0e4, 0.0, 0.0, 0.0, 0.0, 1.0]


def _P(sig=SIG):
    return np.diag(np.asarray(sig) ** 2)


def _ok(x, P):
    return C._estimate_ok(x, np.asarray(P).reshape(-1).tolist() if not isinstance(P, list)
                          else P, N)


def test_good_estimate_is_ok():
    assert _ok(_x(), _P())


@pytest.mark.parametrize("case", ["x_bool", "P_text", "x_array", "x_short", "P_short", "x_nan",
                                  "P_inf", "r_low", "r_high", "v_max", "pos_sigma_low",
                                  "pos_sigma_high", "vel_sigma_high", "other_sigma_high",
                                  "asymmetric", "not_pd"])
def test_each_bad_estimate_value_alone_is_refused(case):
    x, P = _x(), _P()
    if case == "x_bool":
        x[6] = True
    elif case == "P_text":
        P = P.reshape(-1).tolist()
        P[3] = "0"
    elif case == "x_array":
        x = np.array(x)
    elif case == "x_short":
        x = x[:-1]
    elif case == "P_short":
        P = P.reshape(-1).tolist()[:-1]
    elif case == "x_nan":
        x[7] = math.nan
    elif case == "P_inf":
        P[2, 5] = P[5, 2] = math.inf
    elif case == "r_low":
        x[:3] = [0.999e6, 0.0, 0.0]
    elif case == "r_high":
        x[:3] = [0.0, C.R_MAX_M * (1 + 1e-9), 0.0]
    elif case == "v_max":
        x[3:6] = [0.0, 0.0, C.V_MAX_MPS]                 # strictly below is required
    elif case == "pos_sigma_low":
        P[1, 1] = (0.99e-3) ** 2
    elif case == "pos_sigma_high":
        P[2, 2] = (C.R_MAX_M * 1.01) ** 2
    elif case == "vel_sigma_high":
        P[4, 4] = (C.V_MAX_MPS * 1.01) ** 2
    elif case == "other_sigma_high":
        P[8, 8] = 101.0 ** 2
    elif case == "asymmetric":
        P[0, 3] = 10 * C.SYMMETRY_RTOL * SIG[0] * SIG[3]
    else:
        P[0, 3] = P[3, 0] = 1.5 * SIG[0] * SIG[3]      # correlation 1.5: not positive definite
    assert not _ok(x, P)


@pytest.mark.parametrize("case", ["r_min", "r_max", "v_below", "sigma_lo", "asym_in_tol",
                                  "other_lo"])
def test_values_on_the_bounds_are_ok(case):
    x, P = _x(), _P()
    if case == "r_min":
        x[:3] = [C.R_MIN_M, 0.0, 0.0]
    elif case == "r_max":
        x[:3] = [0.0, 0.0, C.R_MAX_M]
    elif case == "v_below":
        x[3:6] = [C.V_MAX_MPS * (1 - 1e-9), 0.0, 0.0]
    elif case == "sigma_lo":
        P[0, 0] = 1e-3 ** 2
    elif case == "asym_in_tol":
        P[0, 3] = 0.1 * C.SYMMETRY_RTOL * SIG[0] * SIG[3]
    else:
        P[8, 8] = 100.0 ** 2
    assert _ok(x, P)


# -- scalars: nis, TDB - tau, the last accepted epoch ------------------------------------------

def _grid(k):
    return 60.0 * k


def _scalars(**kw):
    d = {"nis": math.nan, "t_last_accept_s": 300.0, "tdb_minus_tau_s": 0.5, "k_state": 10}
    d.update(kw)
    return d


@pytest.mark.parametrize("kw", [{}, {"nis": 0.0}, {"nis": 7}, {"t_last_accept_s": 0.0},
                                {"t_last_accept_s": 600.0}, {"tdb_minus_tau_s": -999.0}])
def test_good_scalars_are_ok(kw):
    assert C._scalars_ok(_scalars(**kw), _grid)


@pytest.mark.parametrize("kw", [{"nis": "1"}, {"nis": True}, {"nis": -1e-12}, {"nis": math.inf},
                                {"tdb_minus_tau_s": math.nan}, {"tdb_minus_tau_s": 1e3},
                                {"tdb_minus_tau_s": -1e3}, {"tdb_minus_tau_s": None},
                                {"t_last_accept_s": math.nan}, {"t_last_accept_s": -1e-3},
                                {"t_last_accept_s": 600.001}, {"t_last_accept_s": "300"}])
def test_each_bad_scalar_alone_is_refused(kw):
    assert not C._scalars_ok(_scalars(**kw), _grid)


# -- schedule and fault monitor ------------------------------------------------------------------

NP = 3


def _schedule(**kw):
    s = {"mode": MODE_DWELL, "target": 1, "left": 4, "rr": 2, "dwell_start_k": 7,
         "dwell_cycle": 1, "n_sun_exclusions": 0, "skip": [False, True, False],
         "suspended": False}
    s.update(kw)
    return s


@pytest.mark.parametrize("kw", [{}, {"target": -1}, {"target": NP - 1}, {"mode": MODE_SLEW},
                                {"mode": MODE_IDLE}, {"rr": 0}, {"dwell_start_k": 10}])
def test_good_schedule_is_ok(kw):
    assert C._schedule_ok(_schedule(**kw), NP, 10)


@pytest.mark.parametrize("kw", [{"target": -2}, {"target": NP}, {"target": 1.0},
                                {"mode": 3}, {"rr": NP}, {"rr": -1}, {"left": -1},
                                {"dwell_cycle": True}, {"dwell_start_k": 11},
                                {"skip": [False, True]}, {"skip": [0, 1, 0]},
                                {"suspended": 0}, {"n_sun_exclusions": 2**31}])
def test_each_bad_schedule_value_alone_is_refused(kw):
    assert not C._schedule_ok(_schedule(**kw), NP, 10)


def _monitor(**kw):
    m = {"run": 2, "n_faults": 0, "in_run": [False, True, False], "last_fault_s": math.nan}
    m.update(kw)
    return m


@pytest.mark.parametrize("kw", [{}, {"last_fault_s": 1e9}, {"run": 0}])
def test_good_monitor_is_ok(kw):
    assert C._monitor_ok(_monitor(**kw), NP)


@pytest.mark.parametrize("kw", [{"run": -1}, {"n_faults": 1.5}, {"in_run": [False] * 4},
                                {"in_run": [0, 0, 0]}, {"last_fault_s": math.inf},
                                {"last_fault_s": "0"}, {"last_fault_s": None}])
def test_each_bad_monitor_value_alone_is_refused(kw):
    assert not C._monitor_ok(_monitor(**kw), NP)
