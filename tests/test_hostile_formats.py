"""Hostile inputs, file readers: an event, orbit or .par file that is damaged, out of range or
not a regular file is refused in one line naming the file and the field (exit 2), never a
traceback, a hang or a silent wrong answer.

Truth: each file is the real NICER event file or the real Fermi FT2 (tests/data/real) with one
field changed to the hostile value; the physical bounds come from outside our code: the X-ray
era (no X-ray timing data before 1960), the Earth's WGS84 equatorial radius 6378.137 km as the
lowest geocentric distance of an observer, the Sun-Earth L2 distance (1.5e6 km) as the farthest
an Earth-orbit observatory flies.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from astropy.io import fits

from sim.cli import main
from cli_errors import DATA, J0218_PAR, NICER

FERMI = DATA / "J0030+0451_w323_ft1weights.fits"
FT2 = DATA / "lat_spacecraft_weekly_w323_p202_v001.fits"
J0030_PAR = DATA / "J0030+0451_post.par"


def _one_line_error(capsys, argv, within_s=30) -> str:
    """exit 2 with one line on stderr, within `within_s` (a hang fails instead of blocking)."""
    def hang(*_):
        raise TimeoutError(f"xnav {' '.join(argv)} still running after {within_s} s")
    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(within_s)
    try:
        rc = main(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert "\n" not in err and "Traceback" not in err
    return err


def _edited_events(tmp_path, edit, name="ev.evt") -> Path:
    out = tmp_path / name
    with fits.open(NICER) as hdul:
        edit(hdul)
        hdul.writeto(out)
    return out


def _with_card(tmp_path, key, raw) -> Path:
    """The NICER file with its EVENTS header card `key` replaced by the text `key = raw`, byte
    for byte (how a NaN or 1e400 reaches a file: astropy itself will not write them)."""
    def put(hdul):
        hdul["EVENTS"].header[key] = 0.0
    path = _edited_events(tmp_path, put)
    data = bytearray(path.read_bytes())
    events_at = data.index(b"EXTNAME = 'EVENTS")
    header_start = events_at - events_at % 2880
    at = data.index(f"{key:<8}= ".encode(), header_start)
    assert at % 80 == 0
    data[at:at + 80] = f"{key:<8}= {raw:>20}".ljust(80).encode()
    path.write_bytes(bytes(data))
    return path


def _toa(path, *extra):
    return ["toa", "--events", str(path), "--par", str(J0218_PAR), *extra]


@pytest.mark.parametrize("key,raw,expect", [
    ("MJDREFI", "1E30", "MJDREF = "),                  # was OverflowError
    ("TIMEZERO", "1E300", "TIMEZERO + TIME reaches MJD"),  # was OverflowError
    # a card astropy cannot parse: refused when the file is opened, by the card's name
    ("TIMEZERO", "NAN", "damaged FITS header (Unparsable card (TIMEZERO)"),  # was ValueError
    ("TIMEZERO", "1E400", "TIMEZERO = 1E+400 is not finite"),
])
def test_reference_epoch_out_of_range_is_refused(tmp_path, capsys, key, raw, expect):
    err = _one_line_error(capsys, _toa(_with_card(tmp_path, key, raw)))
    assert "ev.evt [EVENTS]" in err and expect in err


def test_time_column_far_outside_the_xray_era_is_refused_also_without_gti(tmp_path, capsys):
    def huge(hdul):
        hdul["EVENTS"].data["TIME"][:] = 1e300
    err = _one_line_error(capsys, _toa(_edited_events(tmp_path, huge), "--no-gti"))
    assert "column TIME" in err and "outside 36934 .. 88069" in err


def test_timeunit_d_is_refused_by_name(tmp_path, capsys):
    # the file's seconds labelled days put the TOA at MJD 1.9e8 with exit 0 before
    def days(hdul):
        hdul["EVENTS"].header["TIMEUNIT"] = "d"
    err = _one_line_error(capsys, _toa(_edited_events(tmp_path, days)))
    assert "TIMEUNIT D not supported" in err


def test_empty_gti_table_is_refused_by_name_and_no_gti_still_works(tmp_path, capsys):
    def empty(hdul):
        g = hdul["GTI"]
        hdul["GTI"] = fits.BinTableHDU(g.data[:0], header=g.header, name="GTI")
    path = _edited_events(tmp_path, empty)
    err = _one_line_error(capsys, _toa(path))                 # was IndexError
    assert "[GTI]: GTI table has no rows" in err
    assert main(_toa(path, "--no-gti", "--json")) == 0


def test_truncated_fits_names_the_file_and_the_table(tmp_path, capsys):
    data = NICER.read_bytes()
    path = tmp_path / "cut.evt"
    path.write_bytes(data[: len(data) // 2])
    err = _one_line_error(capsys, _toa(path))
    assert str(path) in err and "[EVENTS]" in err and "truncated inside this table" in err


@pytest.mark.parametrize("flag", ["--events", "--par", "--tim", "check", "--orbit"])
def test_fifo_or_directory_is_refused_without_hanging(tmp_path, capsys, flag):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in (fifo, tmp_path):
        argv = {"--events": ["toa", "--events", str(target), "--par", str(J0218_PAR)],
                "--par": ["toa", "--events", str(NICER), "--par", str(target)],
                "--tim": ["toa", "--events", str(NICER), "--par", str(J0218_PAR), "--tim",
                          str(target)],
                "check": ["par", "check", str(target)],
                "--orbit": ["toa", "--events", str(FERMI), "--par", str(J0030_PAR), "--orbit",
                            str(target), "--weight-column", "PSRJ0030+0451"]}[flag]
        err = _one_line_error(capsys, argv, within_s=20)
        assert str(target) in err and "not a regular file" in err


def test_dev_zero_as_par_is_refused(capsys):
    err = _one_line_error(capsys, ["toa", "--events", str(NICER), "--par", "/dev/zero"])
    assert "/dev/zero" in err and "not a regular file" in err


# ---- orbit files ---------------------------------------------------------------------------------

def _fporbit(tmp_path, r_scale=1.0, unit="m", nan=False) -> Path:
    """A NICER-style FPorbit table from the real FT2's first 400 positions (metres), written with
    `r_scale` times the values and TUNIT `unit`."""
    with fits.open(FT2) as h:
        d = h["SC_DATA"].data[:400]
        hdr = h["SC_DATA"].header
        t = np.asarray(d["START"], np.float64)
        r = np.asarray(d["SC_POSITION"], np.float64) * r_scale
    if nan:
        r[:] = np.nan
    cols = [fits.Column(name="TIME", format="D", array=t, unit="s")]
    cols += [fits.Column(name=n, format="D", array=r[:, i], unit=unit)
             for i, n in enumerate("XYZ")]
    orb = fits.BinTableHDU.from_columns(cols, name="ORBIT")
    for key in ("MJDREFI", "MJDREFF", "TIMESYS", "TIMEREF", "TIMEZERO", "TIMEUNIT"):
        orb.header[key] = hdr[key]
    path = tmp_path / "ni.orb"
    fits.HDUList([fits.PrimaryHDU(), orb]).writeto(path)
    return path


@pytest.mark.parametrize("r_scale,unit", [(1.0, "km"),      # metres labelled km: x 1000
                                          (1e-3, "m")])     # km labelled m: / 1000
def test_orbit_in_the_wrong_length_unit_is_refused(tmp_path, r_scale, unit):
    from sim.formats import FormatError
    from sim.formats.orbit import read_orbit

    with pytest.raises(FormatError, match=r"ni.orb \[ORBIT\]: position of row 0 is .* km from "
                                          r"the geocentre, outside 6314 .. 1.6e\+06 km"):
        read_orbit(_fporbit(tmp_path, r_scale, unit))
    # the same table with the right label reads (the real FT2's radii: 6903..6929 km)
    (tmp_path / "ok").mkdir()
    assert read_orbit(_fporbit(tmp_path / "ok", 1.0, "m")).kind == "FPORBIT"


def test_orbit_of_nan_is_refused(tmp_path):
    from sim.formats import FormatError
    from sim.formats.orbit import read_orbit

    with pytest.raises(FormatError, match=r"400 of 400 positions are not finite"):
        read_orbit(_fporbit(tmp_path, nan=True))


def test_a_file_cut_inside_a_later_extension_header_is_refused(tmp_path, capsys):
    # the GTI extension's header cut: astropy drops that HDU without a word, and the photons
    # outside the good time were all kept (3361 instead of 660, exit 0)
    def quarter_gti(hdul):
        g = hdul["GTI"]
        start = float(g.data["START"][0])
        span = float(hdul["EVENTS"].data["TIME"].max() - hdul["EVENTS"].data["TIME"].min())
        new = fits.BinTableHDU(g.data[:1].copy(), header=g.header, name="GTI")
        new.data["STOP"][0] = start + span / 4
        hdul["GTI"] = new
    whole = _edited_events(tmp_path, quarter_gti, "whole.evt")
    names = [h.name for h in fits.open(whole)]
    offset = sum(len(h.header.tostring()) + h._data_size + (-h._data_size % 2880)
                 for h in fits.open(whole)[:names.index("GTI")])
    cut = tmp_path / "cut.evt"
    cut.write_bytes(whole.read_bytes()[:offset + 1000])   # inside the GTI header
    err = _one_line_error(capsys, _toa(cut))
    assert str(cut) in err and "not a whole number of 2880-byte FITS blocks" in err


@pytest.mark.parametrize("tunit", ["d", "ms", "day"])
def test_a_time_column_not_in_seconds_is_refused(tmp_path, capsys, tunit):
    def days(hdul):
        hdul["EVENTS"].columns["TIME"].unit = tunit
    err = _one_line_error(capsys, _toa(_edited_events(tmp_path, days), "--no-gti"))
    assert f"column TIME in {tunit!r}: only seconds" in err
