"""A dwell refused for too few events logs how many it had, as a share of the minimum.

The source delivers one event per cycle, mid-cycle; a gap over the first 15 cycles leaves the
first dwell (cycles 0-19) exactly 5 events, counted here from the source's own timeline, while
the schedule asks for 8: the measurement log must hold TOO_FEW_EVENTS with ratio 5 / 8.
"""

import numpy as np

import test_navigator_executive as tne
from flightnav.status import MeasCode
from test_navigator_executive import CYCLE_S, Source, Truth, catalogue, eph  # noqa: F401


def test_too_few_events_logs_the_share_of_the_minimum(eph, catalogue):  # noqa: F811
    truth = Truth(eph, 2)
    nav, _ = tne.make_nav(eph, catalogue, truth, seed=1)
    src = Source(truth, per_cycle=1)
    gap_end_s = 15.0 * CYCLE_S
    src.gaps = [(0.0, gap_end_s)]
    tne.run(nav, src, 21)
    event_times = (np.arange(20) + 0.5) * CYCLE_S               # one per dwell cycle
    n_left = int(np.sum(event_times >= gap_end_s))
    min_events = nav.config.schedule.min_events
    assert (n_left, min_events) == (5, 8)
    entry = nav.log.latest(1)[0]
    assert entry["code"] == MeasCode.TOO_FEW_EVENTS
    assert entry["ratio"] == n_left / min_events            # 0.625: exact in binary
