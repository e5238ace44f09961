"""The .tim reader refuses TOA lines whose values cannot be a TOA (found by benchmarks/fuzz.py):
an MJD that is not finite, an uncertainty that is not a finite positive number, a frequency
that is negative or not finite (Tempo2 FORMAT 1: MHz, 0 meaning infinite). Truth: those
definitions; a good line beside them is read as written."""

from decimal import Decimal

import pytest

from sim.formats import FormatError
from sim.formats.tim import read_tim

GOOD = "a 0.000000 61000.5000000000000000 1.000000 @"


@pytest.mark.parametrize("line", [
    "a 0.000000 -inf 1.000000 @", "a 0.000000 nan 1.000000 @", "a 0.000000 61000.5 0 @",
    "a 0.000000 61000.5 -1 @", "a 0.000000 61000.5 nan @", "a -1e300 61000.5 1.0 @",
    "a inf 61000.5 1.0 @",
])
def test_impossible_toa_values_are_refused_naming_the_line(tmp_path, line):
    path = tmp_path / "x.tim"
    path.write_text(f"FORMAT 1\n{GOOD}\n{line}\n")
    with pytest.raises(FormatError, match="line 3"):
        read_tim(path)


def test_a_good_line_is_read_as_written(tmp_path):
    path = tmp_path / "x.tim"
    path.write_text(f"FORMAT 1\n{GOOD}\n")
    (toa,) = read_tim(path)
    assert toa.mjd == Decimal("61000.5000000000000000") and toa.error_us == 1.0
    assert toa.freq_mhz == 0.0 and toa.site == "@"


def test_every_flag_is_read_as_written(tmp_path):
    # Tempo2 FORMAT 1: after the site, -key value pairs, each kept (PINT keeps them in a dict
    # keyed without the dash); a reader that dropped one, or all, passed every test before
    path = tmp_path / "x.tim"
    path.write_text(f"FORMAT 1\n{GOOD} -fe NICER -be XTI -pn 12 -i 7\n{GOOD}\n")
    flagged, plain = read_tim(path)
    assert flagged.flags == {"fe": "NICER", "be": "XTI", "pn": "12", "i": "7"}
    assert plain.flags == {}
