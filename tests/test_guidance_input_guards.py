"""BPlaneTargeter's argument guards, each bad argument alone; `_min_norm_solve`'s refusals.

Reference: `BPlaneTargeter.solve`'s docstring (x of size propagator.n at TDB t_tcm_s, a B-plane
epoch after the TCM, finite aim; TargetingStatus.BAD_ARGUMENT otherwise, nothing commanded),
TargetingConfig's "b_max_m: largest admissible |B|" (UNREACHABLE beyond it) and the
constructor's documented ranges (max_iter >= 1, dv_max_mps > 0). The guards run before any
propagation, so the cases are fast; the good arguments are shown to pass the guards (a status
other than BAD_ARGUMENT). `_min_norm_solve` is checked against numpy's pseudo-inverse.
"""

import math

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.onboard import OnboardEphemeris
from flightnav.dynamics import Dynamics
from flightnav.guidance import (BPlaneTargeter, TargetingConfig, TargetingStatus,
                                _min_norm_solve)
from flightnav.propagator import FixedStepPropagator

T0 = 8.3e8          # TDB s since J2000 (2026), inside the onboard ephemeris


@pytest.fixture(scope="module")
def targeter():
    prop = FixedStepPropagator(Dynamics(OnboardEphemeris.load_default(), area_to_mass_m2kg=0.01,
                                        cr=1.3))
    return BPlaneTargeter(prop), prop


def _good():
    x = np.array([1.4e11, 4.0e10, 1.0e9, -8.0e3, 2.8e4, 500.0])
    return dict(x=x, t_tcm_s=T0, t_bplane_s=T0 + 0.01 * DAY_S, aim_b_t_m=1e7, aim_b_r_m=-5e6)


@pytest.mark.parametrize("case", ["x_short", "x_nan", "dv_shape", "t_tcm_nan", "t_b_inf",
                                  "t_b_equal", "t_b_before", "aim_t_nan", "aim_r_inf"])
def test_each_bad_argument_alone_is_bad_argument(targeter, case):
    tg, _ = targeter
    a = _good()
    if case == "x_short":
        a["x"] = a["x"][:5]
    elif case == "x_nan":
        a["x"][4] = np.nan
    elif case == "dv_shape":
        a["dv_guess_mps"] = [0.0, 0.0]
    elif case == "t_tcm_nan":
        a["t_tcm_s"] = math.nan
    elif case == "t_b_inf":
        a["t_bplane_s"] = math.inf
    elif case == "t_b_equal":
        a["t_bplane_s"] = a["t_tcm_s"]
    elif case == "t_b_before":
        a["t_bplane_s"] = a["t_tcm_s"] - 1.0
    elif case == "aim_t_nan":
        a["aim_b_t_m"] = math.nan
    else:
        a["aim_b_r_m"] = math.inf
    res = tg.solve(**a)
    assert res.status == TargetingStatus.BAD_ARGUMENT
    assert np.all(res.dv_mps == 0.0) and res.iterations == 0


def test_good_arguments_pass_the_guards(targeter):
    tg, _ = targeter
    res = tg.solve(**_good(), dv_guess_mps=[0.0, 0.0, 0.0])
    assert res.status not in (TargetingStatus.BAD_ARGUMENT, TargetingStatus.UNREACHABLE)


def test_time_targeting_needs_a_finite_closest_approach_aim(targeter):
    _, prop = targeter
    tg = BPlaneTargeter(prop, TargetingConfig(target_time=True))
    assert tg.solve(**_good()).status == TargetingStatus.BAD_ARGUMENT    # aim time NaN
    assert tg.solve(**_good(), aim_t_closest_s=T0 + DAY_S).status != TargetingStatus.BAD_ARGUMENT


def test_aim_beyond_b_max_is_unreachable_and_on_it_is_not(targeter):
    tg, _ = targeter
    b_max = TargetingConfig().b_max_m
    a = _good()
    a["aim_b_t_m"], a["aim_b_r_m"] = 0.6 * b_max, 0.8 * b_max * (1 + 1e-9)
    assert tg.solve(**a).status == TargetingStatus.UNREACHABLE
    a["aim_b_t_m"], a["aim_b_r_m"] = 0.0, b_max
    assert tg.solve(**a).status != TargetingStatus.UNREACHABLE


@pytest.mark.parametrize("cfg", [TargetingConfig(max_iter=0), TargetingConfig(dv_max_mps=0.0),
                                 TargetingConfig(dv_max_mps=math.nan),
                                 TargetingConfig(planet="vulcan")])
def test_constructor_refuses_each_bad_config_alone(targeter, cfg):
    _, prop = targeter
    with pytest.raises(ValueError):
        BPlaneTargeter(prop, cfg)


def test_min_norm_solve_against_the_pseudo_inverse_and_its_refusals():
    rng = np.random.default_rng(4)
    jac, rhs = rng.normal(size=(2, 3)), rng.normal(size=2)
    np.testing.assert_allclose(_min_norm_solve(jac, rhs), np.linalg.pinv(jac) @ rhs, rtol=1e-10)
    assert _min_norm_solve(np.zeros((2, 3)), rhs) is None                 # scale 0
    bad = jac.copy()
    bad[0, 0] = np.nan
    assert _min_norm_solve(bad, rhs) is None                              # scale not finite
    assert _min_norm_solve(np.vstack([jac[0], 2 * jac[0]]), rhs) is None  # rank 1: singular
