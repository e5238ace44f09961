"""RAJ/DECJ sexagesimal text to degrees and back, against astropy's Angle.

Truth: astropy.coordinates.Angle (independent implementation): Angle(text, hourangle or deg).deg
for reading, Angle.to_string(sep=":", pad=True, precision=p, alwayssign for declinations) for
writing, including the values whose seconds round up to 60 (the carry into minutes and into
the hours or degrees). Malformed text is a ValueError naming it (the reader turns it into a
ParFileError naming the line).
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest
from astropy.coordinates import Angle

from ephemeris.parfile import deg_to_sexagesimal, parse_sexagesimal, sexagesimal_to_deg

CARRIES = [150.0, 360.0 - 1e-14, 15.0 - 1e-15, 44.99999999999, 0.0, 1e-13, 89.99999999999999]
RANDOM = list(np.random.default_rng(5).uniform(0.0, 360.0, 12))


def _astropy(deg, hours, decimals):
    return Angle(deg, u.deg).to_string(unit=u.hourangle if hours else u.deg, sep=":",
                                       precision=decimals, pad=True, alwayssign=not hours)


@pytest.mark.parametrize("decimals", [9, 3, 0])
@pytest.mark.parametrize("deg", CARRIES + RANDOM)
def test_right_ascension_is_written_as_astropy_writes_it(deg, decimals):
    assert deg_to_sexagesimal(deg, hours=True, decimals=decimals) == _astropy(deg, True, decimals)


@pytest.mark.parametrize("decimals", [9, 2])
@pytest.mark.parametrize("deg", [-0.5, 20.123456789, -89.99999999999999, 0.0, 45.0 - 1e-13,
                                 -12.000000000001] + [d / 4.0 - 45.0 for d in RANDOM])
def test_declination_is_written_as_astropy_writes_it(deg, decimals):
    assert deg_to_sexagesimal(deg, hours=False, decimals=decimals) == _astropy(deg, False, decimals)


@pytest.mark.parametrize("text, hours", [("10:00:00.0", True), ("23:59:59.999999", True),
                                         ("04:37:15.8961737", True), ("+20:00:00.0", False),
                                         ("-47:15:09.11071", False), ("-00:30:00", False),
                                         ("12:34", True), ("-05", False)])
def test_text_is_read_as_astropy_reads_it(text, hours):
    want = Angle(text, u.hourangle if hours else u.deg).deg
    assert sexagesimal_to_deg(text, hours=hours) == pytest.approx(want, rel=0, abs=1e-12)


@pytest.mark.parametrize("text", ["10:60:00", "10:00:60.0", "ten:00:00", "10h00m00s", ""])
def test_malformed_text_is_a_value_error_naming_it(text):
    with pytest.raises(ValueError, match=repr(text).replace("(", r"\(")):
        parse_sexagesimal(text)
