"""`nav_state_from_snapshot`: each bad a-priori input alone is BAD_INPUT with NaN outputs; a
non-OK fix passes its status through; a good one is laid out as documented.

Reference: the function's docstring (Returns: OK, or the solution's status when it is not OK
"x and P are then NaN", or BAD_INPUT; layout [r, v, c b, c d, srp_scale] per
flightnav.interfaces IDX_*; with a good clock "the snapshot's clock variance is zero and
clock_sigma_s is used instead") and the speed of light 299792458 m/s (SI definition).
"""

import numpy as np
import pytest

from flightnav.snapshot import SnapshotSolution, nav_state_from_snapshot
from flightnav.status import SnapshotStatus

C = 299_792_458.0


def _fix(clock_var=0.0):
    cov = np.zeros((4, 4))
    cov[:3, :3] = np.diag([4e6, 9e6, 1e6])
    cov[3, 3] = clock_var
    return SnapshotSolution(SnapshotStatus.OK, position_m=np.array([1e11, -2e10, 3e9]),
                            clock_offset_s=2e-6, covariance=cov)


V = np.array([10.0, -20.0, 5.0])
PV = np.diag([1.0, 2.0, 3.0])


@pytest.mark.parametrize("case", ["v_short", "pv_shape", "v_nan", "pv_inf", "pv_not_pd"])
def test_each_bad_velocity_input_alone_is_bad_input(case):
    v, pv = V.copy(), PV.copy()
    if case == "v_short":
        v = v[:2]
    elif case == "pv_shape":
        pv = np.eye(4)
    elif case == "v_nan":
        v[0] = np.nan
    elif case == "pv_inf":
        pv[2, 2] = np.inf
    else:
        pv[1, 1] = -1.0
    st, x, p = nav_state_from_snapshot(_fix(), v, pv, clock_sigma_s=1e-6)
    assert st == SnapshotStatus.BAD_INPUT
    assert np.all(np.isnan(x)) and np.all(np.isnan(p))


@pytest.mark.parametrize("status", [SnapshotStatus.AMBIGUOUS, SnapshotStatus.NO_SOLUTION])
def test_a_fix_that_is_not_ok_passes_its_status_and_nans(status):
    sol = _fix()
    sol.status = status
    st, x, p = nav_state_from_snapshot(sol, V, PV, clock_sigma_s=1e-6)
    assert st == status and np.all(np.isnan(x)) and np.all(np.isnan(p))


@pytest.mark.parametrize("clock_var", [0.0, 1e-12])
def test_good_fix_is_laid_out_as_documented(clock_var):
    sol = _fix(clock_var)
    st, x, p = nav_state_from_snapshot(sol, V, PV, clock_sigma_s=3e-7, clock_drift=1e-12,
                                       clock_drift_sigma=2e-11, srp_scale=1.1,
                                       srp_scale_sigma=0.2)
    assert st == SnapshotStatus.OK
    np.testing.assert_array_equal(x[:3], sol.position_m)
    np.testing.assert_array_equal(x[3:6], V)
    assert x[6] == pytest.approx(C * 2e-6) and x[7] == pytest.approx(C * 1e-12) and x[8] == 1.1
    np.testing.assert_array_equal(p[:3, :3], sol.covariance[:3, :3])
    np.testing.assert_array_equal(p[3:6, 3:6], PV)
    cb = C ** 2 * clock_var if clock_var > 0 else (C * 3e-7) ** 2
    assert p[6, 6] == pytest.approx(cb, rel=1e-12)
    assert p[7, 7] == pytest.approx((C * 2e-11) ** 2) and p[8, 8] == pytest.approx(0.04)
    np.testing.assert_array_equal(p, p.T)


# -- SnapshotSolver.solve's input checks ---------------------------------------------------------
# Reference: solve's documented parameters (unit_vectors (m, 3), per-pulsar arrays (m,),
# prior (3,) and (3, 3), periods and sigmas positive, four pulsars to estimate the clock, a
# positive clock sigma as the searched region when estimated) and BAD_INPUT for malformed input.
# The good problem is noise-free: phases n.r / (c P) of a known position (the module's
# first-order model), which the solver must recover.

_N4 = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0]])
_N4[3] /= np.sqrt(3.0)
_P4 = np.array([1.5578e-3, 3.05432e-3, 5.75745e-3, 5.25575e-3])
_R_TRUE = np.array([1.2e5, -3.4e5, 2.2e5])


def _solve_args():
    phase = _N4 @ _R_TRUE / (C * _P4)
    return dict(unit_vectors=_N4.copy(), periods_s=_P4.copy(), phase_cycles=phase,
                phase_sigma_cycles=np.full(4, 1e-4), prior_position_m=_R_TRUE + 200.0,
                prior_position_cov_m2=np.eye(3) * 1e3 ** 2, estimate_clock=True,
                clock_offset_s=0.0, clock_sigma_s=1e-6)


def test_good_snapshot_is_solved():
    from flightnav.snapshot import SnapshotSolver
    sol = SnapshotSolver().solve(**_solve_args())
    assert sol.status == SnapshotStatus.OK
    np.testing.assert_allclose(sol.position_m, _R_TRUE, atol=1.0)


@pytest.mark.parametrize("case", [
    "n_cols", "n_1d", "too_few_for_clock", "too_many", "r0_shape", "p0_shape", "n_nan",
    "period_nan", "phase_inf", "sigma_nan", "r0_nan", "p0_inf", "period_zero", "sigma_zero",
    "clock_offset_nan", "clock_sigma_inf", "clock_sigma_zero_estimated"])
def test_each_bad_solve_input_alone_is_bad_input(case):
    from flightnav.snapshot import SnapshotSolver
    a = _solve_args()
    if case == "n_cols":
        a["unit_vectors"] = np.hstack([a["unit_vectors"], np.zeros((4, 1))])
    elif case == "n_1d":
        a["unit_vectors"] = a["unit_vectors"][0]
    elif case == "too_few_for_clock":
        for k in ("unit_vectors", "periods_s", "phase_cycles", "phase_sigma_cycles"):
            a[k] = a[k][:3]
    elif case == "too_many":
        for k in ("unit_vectors", "periods_s", "phase_cycles", "phase_sigma_cycles"):
            a[k] = np.concatenate([a[k], a[k][:1]])        # 5 pulsars, solver sized for 4
    elif case == "r0_shape":
        a["prior_position_m"] = a["prior_position_m"][:2]
    elif case == "p0_shape":
        a["prior_position_cov_m2"] = np.eye(4)
    elif case == "clock_offset_nan":
        a["clock_offset_s"] = np.nan
    elif case == "clock_sigma_inf":
        a["clock_sigma_s"] = np.inf
    elif case == "clock_sigma_zero_estimated":
        a["clock_sigma_s"] = 0.0
    else:
        key = {"n": "unit_vectors", "period": "periods_s", "phase": "phase_cycles",
               "sigma": "phase_sigma_cycles", "r0": "prior_position_m",
               "p0": "prior_position_cov_m2"}[case.split("_")[0]]
        bad = {"nan": np.nan, "inf": np.inf, "zero": 0.0}[case.split("_")[1]]
        a[key] = np.array(a[key], dtype=float)
        a[key].flat[1] = bad
    solver = SnapshotSolver(max_pulsars=4)
    assert solver.solve(**a).status == SnapshotStatus.BAD_INPUT


def test_a_known_clock_needs_no_clock_sigma_and_three_pulsars_suffice():
    from flightnav.snapshot import SnapshotSolver
    a = _solve_args()
    for k in ("unit_vectors", "periods_s", "phase_cycles", "phase_sigma_cycles"):
        a[k] = a[k][:3]
    a.update(estimate_clock=False, clock_sigma_s=0.0)
    sol = SnapshotSolver(max_pulsars=3).solve(**a)
    assert sol.status != SnapshotStatus.BAD_INPUT
    assert sol.status == SnapshotStatus.OK
    np.testing.assert_allclose(sol.position_m, _R_TRUE, atol=1.0)
