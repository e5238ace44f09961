"""FixedStepPropagator's constructor guards, each bad argument alone, the accepted bounds, and
`n_steps_for` at its boundaries.

Reference: the class docstring and ValueError messages (step_s finite and > 0, max_steps >= 1,
Picard nodes in 4..128, a Picard step no longer than the last NODE_RULE entry without explicit
nodes, Picard max_iter >= 2, a known Runge-Kutta method); `n_steps_for`: "Fewest equal steps no
longer than step_s covering dt_s (at least 1)", i.e. ceil(|dt| / step) by hand, and 1 for a
non-finite dt (its code's documented fallback, the propagate call then refuses the dt).
"""

import math
import types

import numpy as np
import pytest

from flightnav.dynamics import Dynamics
from flightnav.propagator import MAX_PICARD_STEP_S, FixedStepPropagator

DAY = 86_400.0


@pytest.fixture(scope="module")
def dyn():
    eph = types.SimpleNamespace(bodies=("sun",), gm_m3s2=np.array([1.32712440018e20]))
    return Dynamics(eph)


@pytest.mark.parametrize("kwargs, words", [
    ({"step_s": math.nan}, "step_s"), ({"step_s": math.inf}, "step_s"), ({"step_s": 0.0}, "step_s"),
    ({"step_s": -DAY}, "step_s"), ({"max_steps": 0}, "max_steps"),
    ({"nodes": 3}, "nodes must be in 4..128"), ({"nodes": 129}, "nodes must be in 4..128"),
    ({"step_s": MAX_PICARD_STEP_S * 1.001}, "give nodes= explicitly"),
    ({"max_iter": 1}, "max_iter must be >= 2"),
])
def test_each_bad_picard_argument_alone_is_refused(dyn, kwargs, words):
    kw = {"step_s": DAY, "method": "picard"}
    kw.update(kwargs)
    with pytest.raises(ValueError, match=words):
        FixedStepPropagator(dyn, **kw)


@pytest.mark.parametrize("kwargs", [{"nodes": 4}, {"nodes": 128}, {"max_iter": 2},
                                    {"step_s": MAX_PICARD_STEP_S}, {"max_steps": 1},
                                    {"step_s": 2 * MAX_PICARD_STEP_S, "nodes": 64}])
def test_picard_bounds_are_accepted(dyn, kwargs):
    kw = {"step_s": DAY, "method": "picard"}
    kw.update(kwargs)
    p = FixedStepPropagator(dyn, **kw)
    assert p.n == 6 and p.step_s == kw["step_s"]


def test_a_runge_kutta_method_ignores_picard_arguments_and_an_unknown_one_is_refused(dyn):
    p = FixedStepPropagator(dyn, step_s=DAY, method="rk8", nodes=3, max_iter=1,
                            estimate_srp_scale=True)
    assert p.n == 7 and p.phi_out.shape == (7, 7)
    with pytest.raises(ValueError, match="unknown integration method"):
        FixedStepPropagator(dyn, step_s=DAY, method="rk99")


@pytest.mark.parametrize("dt, k", [(0.0, 1), (DAY, 1), (DAY * (1 + 1e-13), 1),
                                   (DAY * (1 + 1e-9), 2), (-3 * DAY, 3), (2.5 * DAY, 3),
                                   (math.nan, 1), (math.inf, 1)])
def test_n_steps_for_is_the_ceiling_of_dt_over_step(dyn, dt, k):
    p = FixedStepPropagator(dyn, step_s=DAY, method="rk8")
    assert p.n_steps_for(dt) == k
