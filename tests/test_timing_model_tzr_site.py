"""A TZR reference at an observatory is refused naming the TZRSITE line (flight needs the SSB).

The flight model places the TZR TOA at the solar-system barycentre; a TOA at an observatory
(here Arecibo, TEMPO code 3) needs the ground conversion first. The refusal must name the
file, the TZRSITE line (counted here in the text) and the field.
"""

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile
from ephemeris.timing_model import tzr_reference

TEXT = ("PSR J0000+0000\nRAJ 04:37:15.8\nDECJ -47:15:09.0\nF0 100.0\nPEPOCH 55000\n"
        "TZRMJD 55000.25\nTZRSITE 3\nTZRFRQ 1400\n")


def test_observatory_tzr_is_refused_at_its_line():
    with pytest.raises(ParFileError) as err:
        tzr_reference(ParFile.parse(TEXT, "tzr_site.par"))
    assert (err.value.source, err.value.key) == ("tzr_site.par", "TZRSITE")
    assert err.value.line == TEXT.splitlines().index("TZRSITE 3") + 1
    assert "xnav par convert" in str(err.value)
