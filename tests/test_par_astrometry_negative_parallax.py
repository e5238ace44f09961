"""A negative parallax is refused naming the file, the PX line and the field.

The expectation is the line number of PX in the shipped J0437-4715 .par text, found here by
splitting its lines (not by our reader); the value -0.5 mas replaces the real 6.37.
"""

import pytest

from ephemeris.par_astrometry import distance_m
from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile
from ephemeris.pulsars import get_pulsar


def test_negative_parallax_is_refused_at_its_line():
    lines = open(get_pulsar("J0437-4715").par.source, encoding="utf-8").read().splitlines()
    lineno = next(i for i, ln in enumerate(lines, 1) if ln.split()[:1] == ["PX"])
    lines[lineno - 1] = "PX -0.5"
    par = ParFile.parse("\n".join(lines) + "\n", "J0437-4715-negative-px.par")
    with pytest.raises(ParFileError) as err:
        distance_m(par)
    assert err.value.line == lineno and err.value.key == "PX"
    assert str(err.value).startswith(f"J0437-4715-negative-px.par, line {lineno}: field PX: ")
    assert "negative parallax -0.5 mas" in str(err.value)
