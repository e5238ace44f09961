"""A segment that cannot be built hands the cycle back for exactly `max_cycles` cycles.

The contract is flightnav/grid_segment.py's module docstring: a failed build hands the cycle
back to the per-call propagation, "which then runs for `max_cycles` cycles before the next
attempt". The oracle is that count, exact: a Sun-only ephemeris whose window has closed makes
every build fail (EPHEMERIS_WINDOW), so each attempt shows as one more `n_failed`.
"""

from __future__ import annotations

import numpy as np

from fakes import SunOnly
from flightnav.config import DynamicsConfig, FilterConfig, NavigatorConfig
from flightnav.state_model import StateModel
from flightnav.status import PropagationStatus
from test_navigator_executive import CYCLE_S, T0


class ClosedSun(SunOnly):
    start_s, end_s = 0.0, 0.5 * CYCLE_S       # not one whole cycle left from t = 0


def _model():
    cfg = NavigatorConfig(t0=T0, cycle_s=CYCLE_S, filter=FilterConfig(estimate_srp_scale=True),
                          dynamics=DynamicsConfig(step_s=CYCLE_S, propagate_per_dwell=True))
    return StateModel(cfg, ClosedSun(), 9)


def test_a_fresh_segment_tries_a_build_on_its_first_call():
    """No back-off before the first attempt: the very first call tries a build."""
    model = _model()
    x = np.zeros(9)
    x[0], x[4], x[8] = 1.496e11, 29_780.0, 1.0
    assert model.segment.next(x, 0.0, CYCLE_S) is None
    assert model.segment.n_failed == 1 and model.segment.n_built == 0


def test_failed_build_backs_off_for_max_cycles_then_retries():
    model = _model()
    seg = model.segment
    m = seg.max_cycles
    assert m >= 3                                  # the count below must be able to differ
    x = np.zeros(9)
    x[0], x[4], x[8] = 1.496e11, 29_780.0, 1.0
    for attempt in range(1, 4):
        # the attempt itself: one more failure, the cycle handed back
        assert seg.next(x, 0.0, CYCLE_S) is None
        assert seg.n_failed == attempt
        # then max_cycles calls handed back without a build attempt
        for _ in range(m):
            assert seg.next(x, 0.0, CYCLE_S) is None
            assert seg.n_failed == attempt
    assert seg.n_built == 0 and seg.n_served == 0
    # the state model falls back to the per-call propagation and reports its status
    st = model.step(x, 0.0, CYCLE_S)[0]
    assert st == PropagationStatus.EPHEMERIS_WINDOW
