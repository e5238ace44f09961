"""A glitch epoch (GLEP_n) is an MJD like any epoch: outside 1900-2091 it is refused by line.

MJD 15020 is 1900 January 1 and MJD 85000 is in 2091 (MJD = JD - 2400000.5; checked here
with astropy's Time, not our conversion). A GLEP_1 of 100.0 (a day count, not an MJD: a
typical corruption) must be refused naming its line, as PEPOCH would be; MJD 55100 accepted.
"""

import pytest
from astropy.time import Time

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile

HEAD = "PSR J0000+0000\nRAJ 04:37:15.8\nDECJ -47:15:09.0\nF0 100.0\nPEPOCH 55000\n"


def test_the_range_is_1900_to_2091():
    assert Time(15020.0, format="mjd", scale="tdb").datetime.year == 1900   # 1900-01-01 00:00
    assert Time(85000.0, format="mjd", scale="tdb").datetime.year == 2091


@pytest.mark.parametrize(("text", "key", "line"), [
    (HEAD + "GLEP_1 100.0\nGLPH_1 0.0\nGLF0_1 1e-9\n", "GLEP_1", 6),
    (HEAD.replace("PEPOCH 55000", "PEPOCH 100.0"), "PEPOCH", 5)])
def test_epoch_outside_the_range_is_refused_at_its_line(text, key, line):
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text, "glitch.par").validate()
    assert err.value.key == key and err.value.line == line
    assert "outside 15020 .. 85000" in str(err.value)


def test_glitch_epoch_inside_the_range_is_accepted():
    par = ParFile.parse(HEAD + "GLEP_1 55100.0\nGLPH_1 0.0\nGLF0_1 1e-9\n", "glitch.par")
    par.validate()
    assert float(par.get_decimal("GLEP_1")) == 55100.0
