"""Small documented guards no other fast test runs, each beside the case it guards.

References (docstrings): the scheduler's Sun angles are "False when ... the Sun's position is not
available (outside the ephemeris ...; the schedule does not block on it)": a pulsar inside the
limit is then observed; EventRing's capacity must be >= 1; a glitch notice (and every pulsar
command) for a name not in the table answers UNKNOWN_PULSAR; for a known one its epoch is kept
(a model fitted before it becomes suspect: none here, with no model uploaded, nothing is).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.config import ScheduleConfig, TimingConfig
from flightnav.event_queue import EventRing
from flightnav.scheduler import Scheduler
from flightnav.status import SuspectReason, UplinkCode
from flightnav.timing_manager import TimingModelManager


class SunSomewhere:
    bodies = ("sun",)

    def __init__(self, status):
        self.status = status

    def positions_into(self, t_s, out):
        out[:] = 0.0
        out[0, 0] = 2.0 ** 37
        return self.status


def test_without_the_suns_position_the_sun_limit_does_not_block():
    n_hat = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])     # pulsar 0 right at the Sun
    cfg = ScheduleConfig(pulsars=("a", "b"), dwell_s=4000.0, slew_s=0.0, sun_exclusion_deg=30.0)
    known = Scheduler(cfg, 2000.0, n_hat, SunSomewhere(0))
    known.begin_next(0, 0.0, np.zeros(3))
    assert known.target == 1 and known.n_sun_exclusions == 1       # passed for the Sun
    unknown = Scheduler(cfg, 2000.0, n_hat, SunSomewhere(2))       # outside the ephemeris
    unknown.begin_next(0, 0.0, np.zeros(3))
    assert unknown.target == 0 and unknown.n_sun_exclusions == 0 and not unknown.sun_flag


def test_an_event_ring_needs_room_for_one_event():
    for bad in (0, -1):
        with pytest.raises(ValueError, match=rf"EventRing: capacity must be >= 1, got {bad}"):
            EventRing(bad)
    assert EventRing(1) is not None


def test_a_glitch_notice_names_a_known_pulsar_and_marks_an_older_model_suspect():
    tm = TimingModelManager(["a", "b"], ["isolated", "isolated"], TimingConfig(),
                            lambda i, age: 1e-8)
    t = MissionTime(852_076_800, 0.0)
    assert tm.glitch(itf.GlitchNotice("zz", t)) == UplinkCode.UNKNOWN_PULSAR
    assert tm.glitch(itf.GlitchNotice("", t)) == UplinkCode.UNKNOWN_PULSAR
    assert tm.suspect.tolist() == [SuspectReason.NONE] * 2
    assert tm.clear_suspect("zz") == UplinkCode.UNKNOWN_PULSAR
    assert tm.glitch(itf.GlitchNotice("b", t)) == UplinkCode.OK
    assert tm.last_glitch_s[1] == float(t.to_seconds()) and math.isinf(tm.last_glitch_s[0])
    assert tm.suspect.tolist() == [SuspectReason.NONE] * 2          # no model yet: none suspect
