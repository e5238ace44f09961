"""A barycentric TZR reference at a finite frequency is refused when dispersion moves it.

The dispersion delay is DM / (K f^2) (K = 2.41e-4 MHz^-2 pc cm^-3 s^-1): zero at infinite
frequency, about 0.05 s for DM 25 at 1400 MHz. A TZR TOA at TZRFRQ 1400 with a DM term is
therefore not the infinite-frequency reference the flight phase needs (refused, naming the
TZRFRQ line); at infinite frequency (TEMPO's TZRFRQ 0 or inf), or at 1400 MHz without any
frequency-dependent term, it is accepted as written (TZRMJD).
"""

from decimal import Decimal

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile
from ephemeris.timing_model import tzr_reference

HEAD = ("PSR J0000+0000\nRAJ 04:37:15.8\nDECJ -47:15:09.0\nF0 100.0\nPEPOCH 55000\n"
        "TZRMJD 55000.25\nTZRSITE @\n")


def test_finite_frequency_reference_with_dispersion_is_refused_at_its_line():
    par = ParFile.parse(HEAD + "TZRFRQ 1400\nDM 25.0\n", "tzr.par")
    with pytest.raises(ParFileError) as err:
        tzr_reference(par)
    assert err.value.key == "TZRFRQ" and err.value.line == 8
    assert "1400 MHz" in str(err.value) and "DM" in str(err.value)


@pytest.mark.parametrize("tail", ["TZRFRQ 0\nDM 25.0\n", "TZRFRQ inf\nDM 25.0\n",
                                  "TZRFRQ 1400\n", "DM 25.0\n"])
def test_infinite_frequency_or_no_dispersion_is_the_tzrmjd(tail):
    par = ParFile.parse(HEAD + tail, "tzr.par")
    got = tzr_reference(par)
    n, f = got.diff_parts(par.get_mjd("PEPOCH"))
    assert Decimal(int(n)) + Decimal(float(f)) == Decimal("0.25") * 86400
