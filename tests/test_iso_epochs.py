"""`sim.formats.iso_epochs` (ERFA directly) writes the text astropy's Time gives, epoch for epoch:
over 1960..2049, at every precision the products use, and across leap seconds."""

import numpy as np
import pytest

from ephemeris.timescales import (MissionTime, mission_to_astropy, mission_to_utc_iso,
                                  utc_to_mission)
from sim.formats.iso_epochs import tdb_isot, utc_isot

YEAR_S = 365.25 * 86400


def _random_epochs(n=20000, seed=3):
    rng = np.random.default_rng(seed)
    sec = rng.integers(int(-40 * YEAR_S), int(49 * YEAR_S), n)
    return MissionTime(sec, rng.random(n))


def _around_leap_seconds():
    ends = utc_to_mission(["2008-12-31T23:59:59", "2012-06-30T23:59:59", "2015-06-30T23:59:59",
                           "2016-12-31T23:59:59"])
    sec = np.concatenate([ends.sec[i] + np.arange(-3, 4) for i in range(len(ends.sec))])
    return MissionTime(sec, np.tile(np.linspace(0.0, 0.9999995, 7), len(ends.sec)))


@pytest.mark.parametrize("precision", [0, 3, 6, 9])
@pytest.mark.parametrize("epochs", [_random_epochs, _around_leap_seconds])
def test_the_text_is_astropys(epochs, precision):
    t = epochs()
    assert utc_isot(t, precision) == [str(s) for s in mission_to_utc_iso(t, precision)]
    ref = mission_to_astropy(t)
    ref.precision = precision
    assert tdb_isot(t, precision) == [str(s) for s in ref.isot]


def test_one_epoch_gives_one_string():
    t = MissionTime(int(26.8 * YEAR_S), 0.25)
    assert utc_isot(t, 3) == str(mission_to_utc_iso(t, 3))
    assert isinstance(utc_isot(t, 3), str) and isinstance(tdb_isot(t), str)
