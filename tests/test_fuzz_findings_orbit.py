"""Fuzz findings, orbit files (benchmarks/fuzzing/orbit.py): one corrupted position row was
accepted (the chord between samples at 7e4-1.5e5 m/s), and a bit flip in a column card
(TTYPE1) raised astropy's VerifyError (`KeyError: 'recformat'` after others) instead of one
line naming the file.

Expectations: no Earth orbiter is faster than the escape speed at the Earth's surface
(11.2 km/s), and a chord between samples is never faster than the orbit; a damaged header is
refused by a FormatError naming the file. The bases are the benchmark's: the real Fermi FT2's
first rows, and an FPorbit table made from them.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from astropy.io import fits

from benchmarks.fuzzing import orbit as fuzz_orbit
from sim.formats import FormatError
from sim.formats.orbit import read_orbit


@pytest.fixture(scope="module")
def bases():
    return fuzz_orbit.base_files()


def test_the_bases_are_read(tmp_path, bases):
    for i, raw in enumerate(bases):
        (tmp_path / f"{i}.fits").write_bytes(raw)
        assert len(read_orbit(tmp_path / f"{i}.fits").times.sec) == fuzz_orbit.N_ROWS


@pytest.mark.parametrize("col,row,value_km", [("Y", 6, -10335.531), ("Z", 12, 0.9211128125),
                                              ("Z", 55, 4416.014625)])
def test_one_corrupted_fporbit_row_is_refused(tmp_path, bases, col, row, value_km):
    # the fuzzer's cases: each row stays at an Earth-orbit radius, but the chords to its
    # neighbours 30 s away are 26-85 km/s
    with fits.open(io.BytesIO(bases[1])) as h:
        h[1].data[col][row] = value_km
        h.writeto(tmp_path / "bad.fits")
    with pytest.raises(FormatError, match=str(tmp_path / "bad.fits")) as err:
        read_orbit(tmp_path / "bad.fits")
    assert "km/s" in str(err.value)


def test_a_damaged_column_card_is_one_line_naming_the_file(tmp_path, bases):
    raw = bases[1]
    i = raw.find(b"TTYPE1  = '")
    bad = raw[:i + 10] + b"\x07" + raw[i + 11:]                  # the opening quote flipped
    path = tmp_path / "card.fits"
    path.write_bytes(bad)
    with pytest.raises(FormatError, match=str(path)) as err:
        read_orbit(path)
    assert "\n" not in str(err.value)
