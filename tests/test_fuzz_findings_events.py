"""Fuzz findings, event files (benchmarks/fuzzing/events.py): overlapping or inverted GTIs
(a corrupted START[10] = -429147208.6) kept rows astropy's reading of the GTIs would not
(`_inside` looks only at the latest start), a GTI table in another TIMESYS was read as the
events', and bit flips in header cards raised astropy's VerifyError / AttributeError.

Expectations: a GTI table lists disjoint intervals (OGIP; stingray's check_gtis refuses
overlapping and inverted ones too), so both are refused by row; START/STOP are in their table's
TIMESYS (astropy's reading), a different one is refused; a damaged card is one FormatError line
naming the file. Bases: the benchmark's cut of the real NICER file.
"""

from __future__ import annotations

import io

import pytest
from astropy.io import fits

from benchmarks.fuzzing import events as fuzz_events
from sim.formats import FormatError
from sim.formats.ogip_events import read_events


@pytest.fixture(scope="module")
def nicer():
    return fuzz_events.base_files()[0]


def _write(tmp_path, raw, edit):
    with fits.open(io.BytesIO(raw)) as h:
        edit(h)
        h.writeto(tmp_path / "e.fits")
    return tmp_path / "e.fits"


def test_the_base_is_read(tmp_path, nicer):
    assert len(read_events(_write(tmp_path, nicer, lambda h: None)).times.sec) > 0


def _gti_start(i, value):
    def edit(h):
        h["GTI"].data["START"][i] = value
    return edit


@pytest.mark.parametrize("edit,word", [
    (lambda h: h["GTI"].data["START"].__setitem__(1, h["GTI"].data["START"][0]), "overlap"),
    (lambda h: h["GTI"].data["STOP"].__setitem__(0, h["GTI"].data["START"][0] - 10.0),
     "inverted"),
    (lambda h: h["GTI"].header.__setitem__("TIMESYS", "UTC"), "TIMESYS"),
], ids=["overlap", "inverted", "timesys"])
def test_damaged_gtis_are_refused_by_name(tmp_path, nicer, edit, word):
    with fits.open(io.BytesIO(nicer)) as h:
        assert len(h["GTI"].data) >= 2
    path = _write(tmp_path, nicer, edit)
    with pytest.raises(FormatError, match=word) as err:
        read_events(path)
    assert str(path) in str(err.value) and "GTI" in str(err.value)


def test_a_damaged_column_card_is_one_line_naming_the_file(tmp_path, nicer):
    i = nicer.find(b"TFORM1  = '")
    path = tmp_path / "card.fits"
    path.write_bytes(nicer[:i + 10] + b"\x07" + nicer[i + 11:])
    with pytest.raises(FormatError, match=str(path)) as err:
        read_events(path)
    assert "\n" not in str(err.value)
