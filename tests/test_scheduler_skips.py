"""A pulsar skipped by command passes its turn in the round robin; all skipped: idle.

Truth: the scheduler's documented rule (flightnav/scheduler.py docstring, docs/interfaces.md):
"A pulsar skipped by command ... passes its turn to the next"; with every pulsar skipped the
schedule idles and retries at the next cycle. No Sun limit here (sun_exclusion_deg = 0).
"""

import numpy as np

from flightnav.config import ScheduleConfig
from flightnav.scheduler import MODE_DWELL, MODE_IDLE, Scheduler


class NoEphemeris:
    bodies = ("sun",)

    def positions_into(self, t_s, out):
        raise AssertionError("no Sun limit: the ephemeris is not asked")


def _scheduler():
    cfg = ScheduleConfig(pulsars=("a", "b", "c"), dwell_s=4000.0, slew_s=0.0)
    return Scheduler(cfg, 2000.0, np.eye(3), NoEphemeris())


def test_a_skipped_pulsar_passes_its_turn_to_the_next():
    s = _scheduler()
    s.skip[0] = True
    targets = []
    for k in range(4):
        s.begin_next(2 * k, 4000.0 * k, np.zeros(3))
        assert s.mode == MODE_DWELL
        targets.append(s.target)
    assert targets == [1, 2, 1, 2]
    s.skip[:] = [False, True, True]
    s.begin_next(8, 16000.0, np.zeros(3))
    assert s.target == 0


def test_every_pulsar_skipped_idles():
    s = _scheduler()
    s.skip[:] = True
    s.begin_next(0, 0.0, np.zeros(3))
    assert s.mode == MODE_IDLE and s.target_index == -1
