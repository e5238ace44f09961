"""The Picard propagator's segment rules and its non-convergence, and a zero-length propagation.

References: the node table NODE_RULE written in flightnav/propagator.py's module notes (a
segment of at most 1 d uses degree 8, 5 d 16, 10 d 24, 20 d 32, 40 d 48; longer ones refused
unless `nodes` is given, which then fixes the degree); its docstring (`max_iter`: the iteration
limit per segment, NOT_CONVERGED beyond it; outputs then hold the input state and the identity,
as for every failure); a zero-length interval changes nothing (the state, the identity STM and no
TDB - tau increment, exactly).
"""

from __future__ import annotations

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from flightnav.dynamics import Dynamics
from flightnav.propagator import FixedStepPropagator, PropagationStatus


@pytest.fixture(scope="module")
def setup():
    from ephemeris.onboard import OnboardEphemeris

    eph = OnboardEphemeris.load_default()
    dyn = Dynamics(eph)
    t0 = 8.6e8
    re, ve = eph.posvel("earth", t0)
    return dyn, t0, np.concatenate([re + 1e9, ve + 2e3])


def test_the_degree_follows_the_node_table_and_a_fixed_nodes_count(setup):
    dyn, t0, x0 = setup
    p = FixedStepPropagator(dyn, step_s=DAY_S)
    for days, deg in ((0.01, 8), (1.0, 8), (1.001, 16), (5.0, 16), (5.5, 24), (10.0, 24),
                      (10.5, 32), (20.0, 32), (20.5, 48), (40.0, 48), (-3.0, 16)):
        assert p.degree_for(days * DAY_S) == deg, days
    assert FixedStepPropagator(dyn, step_s=DAY_S, nodes=12).degree_for(30 * DAY_S) == 12
    for step_days, deg in ((1.0, 8), (4.0, 16), (12.0, 32)):
        q = FixedStepPropagator(dyn, step_s=step_days * DAY_S)
        assert q.propagate(x0, t0, step_days * DAY_S)[0] == PropagationStatus.OK
        assert q.last_degree == deg


def test_a_segment_longer_than_the_table_is_refused_unless_nodes_are_given(setup):
    dyn, t0, x0 = setup
    p = FixedStepPropagator(dyn, step_s=DAY_S)
    x_in = x0.copy()
    # 50 d in one explicit step: a 50-d segment
    st, x, phi, dtau = p.propagate(x_in, t0, 50 * DAY_S, n_steps=1)
    assert st == PropagationStatus.BAD_ARGUMENT
    assert np.array_equal(x, x0) and np.array_equal(phi, np.eye(6)) and dtau == 0.0
    # two 25-d segments are within the table; with nodes=64 the 50-d segment is accepted
    assert p.propagate(x_in, t0, 50 * DAY_S, n_steps=2)[0] == PropagationStatus.OK
    assert p.last_degree == 48
    q = FixedStepPropagator(dyn, step_s=50 * DAY_S, nodes=64)
    st, x, _, _ = q.propagate(x_in, t0, 50 * DAY_S)
    assert st == PropagationStatus.OK and q.last_degree == 64
    ref = FixedStepPropagator(dyn, step_s=5 * DAY_S).propagate(x_in, t0, 50 * DAY_S)[1]
    assert np.max(np.abs(x[:3] - ref[:3])) < 1.0          # the same trajectory (m)


def test_an_iteration_limit_too_small_is_not_converged_and_leaves_the_inputs(setup):
    dyn, t0, x0 = setup
    p = FixedStepPropagator(dyn, step_s=10 * DAY_S, max_iter=2)
    st, x, phi, dtau = p.propagate(x0, t0, 10 * DAY_S)
    assert st == PropagationStatus.NOT_CONVERGED
    assert np.array_equal(x, x0) and np.array_equal(phi, np.eye(6)) and dtau == 0.0
    ok = FixedStepPropagator(dyn, step_s=10 * DAY_S)
    assert ok.propagate(x0, t0, 10 * DAY_S)[0] == PropagationStatus.OK
    assert 2 < ok.last_iterations <= 40


@pytest.mark.parametrize("method", ["picard", "rk8", "rk4"])
def test_a_zero_length_propagation_changes_nothing(setup, method):
    dyn, t0, x0 = setup
    p = FixedStepPropagator(dyn, step_s=DAY_S, method=method)
    p.propagate(x0, t0, DAY_S)                     # outputs hold something else first
    st, x, phi, dtau = p.propagate(x0, t0, 0.0)
    assert st == PropagationStatus.OK
    assert np.array_equal(x, x0) and np.array_equal(phi, np.eye(6)) and dtau == 0.0
