"""The Sun exclusion's boundary: a pulsar exactly at the limit angle is observed, in both orders.

Truth: the scheduler's documented rule (flightnav/scheduler.py docstring, docs/interfaces.md):
a pulsar "closer to the Sun than `sun_exclusion_deg`" passes its turn; one exactly at the angle
is not closer, so it keeps its turn, and one a hair inside is passed. The geometry is written
so that the cosine is exact: the Sun along +x at 2**37 m (a power of two: its unit vector is
exactly (1, 0, 0)), pulsar 0 at (cos 30 deg, sin 30 deg, 0) with math.cos's own cosine, so
cos(pulsar-Sun angle) equals the scheduler's math.cos(math.radians(30)) bit for bit.
"""

import math

import numpy as np
import pytest

from flightnav.config import ScheduleConfig
from flightnav.scheduler import Scheduler

LIMIT_DEG = 30.0
SUN_DISTANCE_M = 2.0 ** 37


class SunOnX:
    bodies = ("sun", "earth")

    def positions_into(self, t_s, out):
        out[:] = 0.0
        out[0, 0] = SUN_DISTANCE_M
        out[1, 1] = SUN_DISTANCE_M
        return 0


class FirstEligible:
    """Stands in for the information choice: the lowest index it is allowed."""

    def choose(self, t_s, dwell_s, eligible):
        return int(np.flatnonzero(eligible)[0])


def _n_hat(cos_angle):
    # pulsar 0 at the given cosine from +x; pulsar 1 along +z, 90 deg from the Sun
    return np.array([[cos_angle, math.sqrt(1.0 - cos_angle * cos_angle), 0.0],
                     [0.0, 0.0, 1.0]])


def _scheduler(order, cos_angle):
    cfg = ScheduleConfig(pulsars=("a", "b"), dwell_s=4000.0, slew_s=0.0, order=order,
                         sun_exclusion_deg=LIMIT_DEG)
    s = Scheduler(cfg, 2000.0, _n_hat(cos_angle), SunOnX())
    if order == "information":
        s.info = FirstEligible()
    return s


@pytest.mark.parametrize("order", ["round_robin", "information"])
def test_a_pulsar_exactly_at_the_limit_is_observed(order):
    at_limit = math.cos(math.radians(LIMIT_DEG))
    s = _scheduler(order, at_limit)
    s.begin_next(0, 0.0, np.zeros(3))
    assert s._sun_cos[0] == at_limit          # the geometry is exactly at the limit
    assert s.target == 0
    assert s.n_sun_exclusions == 0 and not s.sun_flag


@pytest.mark.parametrize("order", ["round_robin", "information"])
def test_a_pulsar_a_hair_inside_the_limit_is_passed(order):
    inside = np.nextafter(math.cos(math.radians(LIMIT_DEG)), 1.0)   # a smaller angle
    s = _scheduler(order, inside)
    s.begin_next(0, 0.0, np.zeros(3))
    assert s.target == 1
    assert s.n_sun_exclusions == 1 and s.sun_flag
