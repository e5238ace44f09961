"""The scheduler's count of turns passed for the Sun, in both orders.

Truth: the geometry written here (the Sun along +x seen from the craft at the origin; pulsar 0
along +x, inside a 30 deg cone; pulsars 1 and 2 along +y and +z, 90 deg away) and the counter's
documented meaning: one count per dwell start at which a pulsar's turn was passed for the Sun.
"""

import numpy as np

from flightnav.config import ScheduleConfig
from flightnav.scheduler import Scheduler

AU_M = 1.495978707e11
N_HAT = np.eye(3)


class SunOnX:
    bodies = ("sun", "earth")

    def positions_into(self, t_s, out):
        out[:] = 0.0
        out[0, 0] = AU_M
        out[1, 1] = AU_M
        return 0


class FirstEligible:
    """Stands in for the information choice: the lowest index it is allowed."""

    def choose(self, t_s, dwell_s, eligible):
        return int(np.flatnonzero(eligible)[0])

    def observe_record(self):
        pass


def _scheduler(order):
    cfg = ScheduleConfig(pulsars=("a", "b", "c"), dwell_s=4000.0, slew_s=0.0, order=order,
                         sun_exclusion_deg=30.0)
    return Scheduler(cfg, 2000.0, N_HAT, SunOnX())


def test_round_robin_counts_each_pass():
    s = _scheduler("round_robin")
    targets = []
    for k in range(6):                   # six dwell starts: the robin reaches pulsar 0 twice
        s.begin_next(2 * k, 2000.0 * 2 * k, np.zeros(3))
        targets.append(s.target)
    assert targets == [1, 2, 1, 2, 1, 2]
    assert s.n_sun_exclusions == 3 and s.sun_flag


def test_information_order_counts_each_dwell_start_with_an_excluded_pulsar():
    s = _scheduler("information")
    s.info = FirstEligible()
    for k in range(4):
        s.begin_next(2 * k, 2000.0 * 2 * k, np.zeros(3))
        assert s.target == 1             # pulsar 0 is never offered
    assert s.n_sun_exclusions == 4 and s.sun_flag
