"""The navigator's event counters seen through its views (n_unexpected_events, n_bad_events) and
its propagator view, in the minimal world of `test_navigator_executive`.

References (flightnav/dwell_frame.py notes): events delivered while no dwell runs (the slew
cycle) are drained and counted as unexpected; events flagged EventFlag.BAD are left out of the
dwell's measurement and counted; a dwell's event count is of all it received. Here every cycle
delivers 64 events, the slew cycle too, and every fourth event of the first dwell is BAD.
"""

from __future__ import annotations

import numpy as np

from flightnav.status import EventFlag, MeasCode, RecordFlag
from test_navigator_executive import (Source, Truth, catalogue, eph, make_nav,  # noqa: F401
                                      run)


class EverySource(Source):
    """Events in every cycle (slews too); the first dwell's every fourth one flagged BAD."""

    def queue_cycle(self, k, observing):
        super().queue_cycle(k, True)
        if k < 20:
            self.pending["flags"][::4] = EventFlag.BAD


def test_unexpected_and_bad_events_are_counted(eph, catalogue):
    truth = Truth(eph, 3)
    nav, _ = make_nav(eph, catalogue, truth, seed=6)
    assert nav.propagator is nav.model.propagator
    recs = run(nav, EverySource(truth), 42)
    assert recs["target"][20] == -1 and recs["target"][41] == -1        # the slew cycles
    assert nav.n_unexpected_events == 2 * 64                            # slew cycles 20, 41
    assert nav.n_bad_events == 20 * 16                                  # a quarter of 20 x 64
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [19, 40]
    assert recs["dwell_events"][19] == 20 * 64 and recs["dwell_events"][40] == 20 * 64
    assert np.all(recs["meas_code"][ends] == MeasCode.ACCEPTED)
