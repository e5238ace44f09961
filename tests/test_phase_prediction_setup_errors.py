"""A dwell whose set-up raises inside (a broken position source or upload) ends as a BAD_MODEL
status naming the exception, never as an exception out of the flight code (docs/design.md:
status values instead of exceptions)."""

import numpy as np

from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import utc_to_mission
from flightnav.phase_prediction import DwellContext
from flightnav.status import ToaStatus


def test_an_exception_in_the_set_up_is_a_status_with_its_reason():
    crab = get_pulsar("B0531+21")

    def positions(offsets_s):
        raise ValueError("estimate unavailable")

    ctx = DwellContext(utc_to_mission("2027-01-01T00:00:00"), 0, 10 ** 12, 0.0, 0.0, 0.0, 0.0,
                       positions, crab.unit_vector_icrf, crab.distance_m, crab.timing_model)
    assert ctx.status == ToaStatus.BAD_MODEL
    assert "ValueError: estimate unavailable" in ctx.reason
    assert np.isfinite(ctx.span_s)
