"""Hostile review of issue 23 (rev23): defects found, as regression tests. Each names what should
happen instead. Fixed on branch fix23 (marker removed, assertion sharpened, and further tests
added below): --record onto inputs/products, vector and float32 TIME, H3 under ELL1 (and every
binary key a model ignores, against PINT), TIMEZERI + TIMEZERF, a recording cut by whole
blocks, read_tim's FIFO and repeated flag; compare --out into an input (sim/cli/compare.py);
the string ABS_PHASE and vector PULSE_PHASE columns (replaced by a D / K column, fuzz2's
sim/formats/phase_column.py).

- `xnav run --record FILE` onto the scenario's own trajectory.oem_file: the input is overwritten
  by the FITS recording (exit 0); --truth-oem has this check (rev24), --record not.
- `xnav run --record OUT/summary.json` (or OUT/trajectory.oem): the run's own products overwrite
  the recording (exit 0): the recording asked for is lost.
- an event file whose TIME column is a vector (TFORM 2D): traceback (ValueError) in phases,
  template and toa, not a one-line refusal.
- an event file whose TIME column is float32 (TFORM E: 16 s resolution at 2e8 s): phased and
  templated silently (a profile of rounding).
- a par with BINARY ELL1 and H3: H3 is listed as "modelled" but has no effect (PINT refuses
  the par: H3 is no ELL1 parameter).
- `xnav compare A B --out A`: plots written into an input run folder.
- an event file with TIMEZERI + TIMEZERF (OGIP's split TIMEZERO; PINT reads them) and no TIMEZERO:
  the pair is ignored, every time off by their value (100.5 s here), exit 0.
- `xnav phases --absphase` on a file with a string ABS_PHASE column: kept as it was ("x"), the
  text says "wrote (PULSE_PHASE, ABS_PHASE)"; a vector PULSE_PHASE column: traceback.
- `xnav replay` of a recording cut by 1-3 whole FITS blocks (inside its last table): traceback
  (ValueError from astropy in sim/loop/record.py _check_sums).
- `sim.formats.tim.read_tim`: no regular-file check (a FIFO blocks forever), and a flag given
  twice on a TOA line keeps only the last value (the first silently dropped).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from astropy.io import fits

from cli_errors import J0218_PAR, NICER, one_line_error
from sim.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def oem_scenario(tmp_path_factory):
    base = tmp_path_factory.mktemp("rev23")
    oem = base / "cruise.oem"
    assert main(["trajectory", "--oem", str(oem)]) == 0
    scn = base / "s.toml"
    scn.write_text('[scenario]\nextends = "cruise_to_mars"\nname = "rev23"\ndays = 1\n\n'
                   '[trajectory]\nkind = "oem"\noem_file = "cruise.oem"\ncruise_offset_days = 0\n')
    return scn, oem


def test_record_onto_the_scenario_oem_is_refused(oem_scenario, tmp_path, capsys):
    # reference: the rule --truth-oem already follows (sim/cli/paths.py check_outputs_apart): an
    # output may not be an input; the OEM's bytes are compared before and after
    scn, oem = oem_scenario
    before = oem.read_bytes()
    try:
        err = one_line_error(capsys, ["run", str(scn), "--out", str(tmp_path / "r"),
                                      "--record", str(oem), "--no-plots", "--quiet"])
        assert "input" in err
    finally:
        after = oem.read_bytes()
        oem.write_bytes(before)             # the module's other tests read it
    assert after == before


@pytest.mark.parametrize("product", ["summary.json", "trajectory.oem"])
def test_record_onto_a_run_product_is_refused(tmp_path, capsys, product):
    # reference: sim/loop/closed_loop.py writes summary.json and trajectory.oem into --out; the
    # recording asked for would be overwritten by them
    out = tmp_path / "r"
    err = one_line_error(capsys, ["run", "--days", "1", "--out", str(out), "--record",
                                  str(out / product), "--no-plots", "--quiet"])
    assert "--record" in err and product in err


def _time_column_variant(tmp_path, fmt, array_of):
    with fits.open(NICER) as h:
        t = np.asarray(h[1].data["TIME"], np.float64)
        cols = [fits.Column(name="TIME", format=fmt, array=array_of(t)),
                fits.Column(name="PI", format="I", array=np.asarray(h[1].data["PI"]))]
        hdr = h[1].header.copy()
        for k in list(hdr):
            if k[:5] in ("TTYPE", "TFORM", "TUNIT", "TNULL", "TSCAL", "TZERO", "TDISP", "TLMIN",
                         "TLMAX", "TCTYP", "TCRPX", "TCRVL", "TCDLT"):
                del hdr[k]
        ev = fits.BinTableHDU.from_columns(cols, header=hdr)
        out = tmp_path / f"time_{fmt}.evt"
        fits.HDUList([h[0].copy(), ev, h[2].copy()]).writeto(out, output_verify="ignore")
    return out


@pytest.mark.parametrize("cmd", ["phases", "template", "toa"])
def test_vector_time_column_is_one_line(tmp_path, capsys, cmd):
    # reference: FITS 4.0 sec. 7.3.1 (TFORM rT: r values a row); one time a photon is read
    ev = _time_column_variant(tmp_path, "2D", lambda t: np.stack([t, t], 1))
    argv = [cmd, "--events", str(ev), "--par", str(J0218_PAR)]
    if cmd != "toa":
        argv += ["--out", str(tmp_path / "o")]
    err = one_line_error(capsys, argv)
    assert "column TIME is a vector" in err and "time_2D.evt" in err


def test_float32_time_column_is_refused(tmp_path, capsys):
    # reference: IEEE 754 binary32 has a 24-bit significand: spacing 2^(27-23) = 16 s at 2e8 s
    ev = _time_column_variant(tmp_path, "E", lambda t: t.astype(np.float32))
    err = one_line_error(capsys, ["phases", "--events", str(ev), "--par", str(J0218_PAR),
                                  "--out", str(tmp_path / "o.evt")])
    assert "column TIME is TFORM E" in err and "time_E.evt" in err


def test_h3_under_ell1_is_refused(tmp_path, capsys):
    # reference: PINT 1.1.8 refuses H3 under BINARY ELL1 (H3 is BinaryELL1H's); see the loop below
    par = tmp_path / "h3.par"
    par.write_text(J0218_PAR.read_text().replace("PEPOCH", "H3 1e-6\nPEPOCH", 1))
    err = one_line_error(capsys, ["phases", "--events", str(NICER), "--par", str(par),
                                  "--out", str(tmp_path / "o.evt")])
    assert "field H3: not used by binary model ELL1" in err and "BINARY ELL1H" in err


def test_compare_out_into_an_input_run_is_refused(tmp_path, capsys):
    for name, seed in (("a", "1"), ("b", "2")):
        assert main(["run", "--days", "1", "--seed", seed, "--out", str(tmp_path / name),
                     "--no-plots", "--quiet"]) == 0
    capsys.readouterr()
    one_line_error(capsys, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out",
                            str(tmp_path / "a")])


def test_tim_reader_refuses_a_fifo(tmp_path):
    # reference: POSIX open(2) of a FIFO with no writer blocks; a subprocess with a timeout
    fifo = tmp_path / "x.tim"
    os.mkfifo(fifo)
    code = ("import sys; sys.path.insert(0, %r)\nfrom sim.formats import FormatError\n"
            "from sim.formats.tim import read_tim\ntry:\n    read_tim(%r)\n"
            "except FormatError:\n    sys.exit(2)\n" % (str(ROOT), str(fifo)))
    try:
        rc = subprocess.run([sys.executable, "-c", code], timeout=20).returncode
    except subprocess.TimeoutExpired:
        rc = "hang"
    assert rc == 2


def test_tim_flag_given_twice_is_not_dropped(tmp_path):
    # reference: PINT's pint.toa.read_toa_file keeps one value per flag (a dict: the last, XTI);
    # we refuse the line rather than silently lose the other value as PINT does
    from pint.toa import read_toa_file

    from sim.formats import FormatError
    from sim.formats.tim import read_tim

    path = tmp_path / "x.tim"
    path.write_text("FORMAT 1\ntoa1 0.0 61000.5 1.0 @ -i NICER -i XTI\n")
    pint_toas, _ = read_toa_file(str(path))
    assert pint_toas[0].flags["i"] == "XTI"              # PINT: NICER is lost
    with pytest.raises(FormatError, match=r"line 2: flag -i given twice \(NICER and XTI\)"):
        read_tim(path)


@pytest.mark.parametrize("mjd,pint_reads", [("1e300", False), ("1e5", False), ("-5", True),
                                            ("99999.5", True)])
def test_tim_implausible_mjd_is_refused(tmp_path, mjd, pint_reads):
    # reference: PINT's read_toa_file parses the MJD as int(integer part) + fraction: it
    # refuses 1e300 and 1e5, reads -5 and 99999.5 (outside every clock file and ephemeris);
    # we refuse all four by line and field (MJD range 15020 .. 85000, the par reader's)
    from pint.toa import read_toa_file

    from sim.formats import FormatError
    from sim.formats.tim import read_tim

    path = tmp_path / "x.tim"
    path.write_text(f"FORMAT 1\ntoa1 0.0 {mjd} 1.0 @\n")
    try:
        read_toa_file(str(path))
        pint_ok = True
    except ValueError:
        pint_ok = False
    assert pint_ok == pint_reads
    with pytest.raises(FormatError, match=f"line 2: TOA 'toa1': MJD {mjd} is not an MJD in"):
        read_tim(path)


@pytest.mark.parametrize("target", ["/dev/zero", "dir"])
def test_tim_reader_refuses_devices_and_folders(tmp_path, target):
    # reference: os.stat: /dev/zero is a character device (reading it filled memory), a folder
    # raised IsADirectoryError; run in a child capped at 1 GB of address space and 30 s, so a
    # reader without the check fails here (MemoryError, rc 1) instead of exhausting the machine
    path = target if target.startswith("/") else str(tmp_path)
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30))\n"
            "sys.path.insert(0, %r)\nfrom sim.formats import FormatError\n"
            "from sim.formats.tim import read_tim\ntry:\n    read_tim(%r)\n"
            "except FormatError as e:\n    sys.exit(2 if 'not a regular file' in str(e) else 3)\n"
            % (str(ROOT), path))
    try:
        rc = subprocess.run([sys.executable, "-c", code], timeout=30,
                            capture_output=True).returncode
    except subprocess.TimeoutExpired:
        rc = "hang"
    assert rc == 2


@pytest.mark.parametrize("blocks", [1, 3])
def test_recording_cut_by_whole_blocks_is_one_line(tmp_path, capsys, blocks):
    # reference: FITS 4.0 sec. 3.3.2: a table's data is NAXIS1 x NAXIS2 + PCOUNT bytes in whole
    # 2880-byte blocks; cutting whole blocks off the end leaves the last table short
    rec = tmp_path / "rec.fits"
    assert main(["run", "--days", "1", "--out", str(tmp_path / "r"), "--record", str(rec),
                 "--no-plots", "--quiet"]) == 0
    cut = tmp_path / "cut.fits"
    data = rec.read_bytes()
    cut.write_bytes(data[:len(data) - 2880 * blocks])
    capsys.readouterr()
    err = one_line_error(capsys, ["replay", str(cut), "--out", str(tmp_path / "p")])
    assert "cut.fits" in err and "table UPLINKS: truncated" in err


def _toa_mjd(capsys, events, tmp_path):
    assert main(["toa", "--events", str(events), "--par", str(J0218_PAR), "--json"]) == 0
    import json

    return json.loads(capsys.readouterr().out)["toas"][0]["span_start_mjd"]


def test_timezeri_timezerf_are_read_or_refused(tmp_path, capsys):
    # reference: OGIP/93-003 (TIMEZERO may be split into TIMEZERI + TIMEZERF), as PINT reads it
    split, single = tmp_path / "split.evt", tmp_path / "single.evt"
    with fits.open(NICER) as h:
        del h[1].header["TIMEZERO"]
        h[1].header["TIMEZERI"], h[1].header["TIMEZERF"] = 100, 0.5
        h.writeto(split)
    with fits.open(NICER) as h:
        h[1].header["TIMEZERO"] = 100.5
        h.writeto(single)
    capsys.readouterr()
    assert main(["toa", "--events", str(split), "--par", str(J0218_PAR), "--json"]) == 0
    import json

    got = json.loads(capsys.readouterr().out)["toas"][0]["span_start_mjd"]
    assert got == _toa_mjd(capsys, single, tmp_path)      # PINT's fits_utils reads the pair


def _with_column(tmp_path, name, fmt, array):
    with fits.open(NICER) as h:
        cols = [c for c in h[1].columns if c.name not in (name, "PULSE_PHASE")]
        n = len(h[1].data)
        new = fits.ColDefs(cols) + fits.ColDefs([fits.Column(name=name, format=fmt,
                                                             array=array(n))])
        ev = fits.BinTableHDU.from_columns(new, header=h[1].header)
        out = tmp_path / f"{name}_{fmt}.evt"
        fits.HDUList([h[0].copy(), ev, h[2].copy()]).writeto(out, output_verify="ignore")
    return out


def test_existing_string_abs_phase_is_replaced_or_refused(tmp_path, capsys):
    ev = _with_column(tmp_path, "ABS_PHASE", "8A", lambda n: np.array(["x"] * n))
    out = tmp_path / "o.evt"
    if main(["phases", "--events", str(ev), "--par", str(J0218_PAR), "--out", str(out),
             "--absphase"]) == 2:
        return
    with fits.open(out) as h:
        assert h["EVENTS"].columns["ABS_PHASE"].format == "K"


def test_existing_vector_pulse_phase_is_one_line_or_replaced(tmp_path, capsys):
    ev = _with_column(tmp_path, "PULSE_PHASE", "3D", lambda n: np.zeros((n, 3)))
    out = tmp_path / "o.evt"
    rc = main(["phases", "--events", str(ev), "--par", str(J0218_PAR), "--out", str(out)])
    assert rc in (0, 2)
    if rc == 0:
        with fits.open(out) as h:
            assert h["EVENTS"].columns["PULSE_PHASE"].format == "D"


def _split_timezero_file(tmp_path, timezero=None):
    out = tmp_path / "split.evt"
    with fits.open(NICER) as h:
        del h[1].header["TIMEZERO"]
        h[1].header["TIMEZERI"], h[1].header["TIMEZERF"] = 100, 0.5
        if timezero is not None:
            h[1].header["TIMEZERO"] = timezero
        h.writeto(out)
    return out


def test_timezeri_timezerf_match_pint(tmp_path):
    # reference: PINT's pint.fits_utils.read_fits_event_mjds (TIMEZERO absent: TIMEZERI +
    # TIMEZERF) on the same generated file; PINT's float64 MJDs resolve 0.63 us at MJD 58900
    from pint.fits_utils import read_fits_event_mjds

    from ephemeris.constants import MJD_J2000
    from sim.formats.ogip_events import read_events

    path = _split_timezero_file(tmp_path)
    with fits.open(path) as h:
        theirs = read_fits_event_mjds(h["EVENTS"])
    ev = read_events(path, apply_gti=False)
    assert len(ev) == len(theirs)
    ours_s = (ev.times.sec - (theirs[0] - MJD_J2000) * 86_400.0) + ev.times.frac
    theirs_s = (theirs - theirs[0]) * 86_400.0
    assert np.max(np.abs(ours_s - theirs_s)) < 2e-6


@pytest.mark.parametrize("timezero", [0.0, 100.0])
def test_timezero_disagreeing_with_timezeri_is_refused(tmp_path, capsys, timezero):
    # reference: OGIP/93-003: TIMEZERO and TIMEZERI + TIMEZERF are one quantity; 100.0 differs
    # from 100.5 by 0.5 s, far above the 1 ns agreement allowed
    path = _split_timezero_file(tmp_path, timezero)
    err = one_line_error(capsys, ["toa", "--events", str(path), "--par", str(J0218_PAR)])
    assert "TIMEZERO" in err and "disagrees with TIMEZERI + TIMEZERF = 100.5" in err


def test_timezero_agreeing_with_timezeri_is_read(tmp_path, capsys):
    # reference: the same file with TIMEZERO alone (TIMEZERO = TIMEZERI + TIMEZERF = 100.5)
    path = _split_timezero_file(tmp_path, 100.5)
    capsys.readouterr()
    single = tmp_path / "single"
    single.mkdir()
    with fits.open(NICER) as h:
        h[1].header["TIMEZERO"] = 100.5
        h.writeto(single / "s.evt")
    assert _toa_mjd(capsys, path, tmp_path) == _toa_mjd(capsys, single / "s.evt", tmp_path)


def _conflict_mjdref(hdr, primary):
    hdr["MJDREF"] = 40000.0


def _lone_mjdrefi(hdr, primary):
    for h in (hdr, primary):                 # the reader falls back on the primary header
        h.remove("MJDREFF", ignore_missing=True)


def _lone_timezeri(hdr, primary):
    del hdr["TIMEZERO"]
    hdr["TIMEZERI"] = 3


@pytest.mark.parametrize("edit,expect", [(_conflict_mjdref, "MJDREF = 40000.0 disagrees with "
                                                            "MJDREFI + MJDREFF"),
                                         (_lone_mjdrefi, "MJDREFI without MJDREFF"),
                                         (_lone_timezeri, "TIMEZERI without TIMEZERF")])
def test_split_keyword_conflicts_are_refused(tmp_path, capsys, edit, expect):
    # reference: FITS 4.0 sec. 9.2.2 (MJDREF = MJDREFI + MJDREFF); PINT takes MJDREF over the
    # pair silently (pint.fits_utils): a disagreement is a file we cannot tell how to read
    path = tmp_path / "k.evt"
    with fits.open(NICER) as h:
        edit(h[1].header, h[0].header)
        h.writeto(path)
    err = one_line_error(capsys, ["toa", "--events", str(path), "--par", str(J0218_PAR)])
    assert expect in err


def test_int32_and_string_time_columns_are_refused(tmp_path, capsys):
    # reference: FITS 4.0 table 18 (TFORM J = 32-bit integer, A = characters): not a 64-bit time
    for fmt, arr in (("J", lambda t: t.astype(np.int32)), ("20A", lambda t: t.astype("U20"))):
        ev = _time_column_variant(tmp_path, fmt, arr)
        err = one_line_error(capsys, ["toa", "--events", str(ev), "--par", str(J0218_PAR)])
        assert f"column TIME is TFORM {fmt}" in err


def test_vector_pi_column_is_refused(tmp_path, capsys):
    # reference: FITS 4.0 sec. 7.3.1 (TFORM 2I: two values a row); PI is one channel a photon
    ev = _with_column(tmp_path, "PI", "2I", lambda n: np.ones((n, 2), np.int16) * 100)
    err = one_line_error(capsys, ["toa", "--events", str(ev), "--par", str(J0218_PAR),
                                  "--pi-range", "30", "1200"])
    assert "column PI is a vector" in err


# keys we refuse although PINT 1.1.8 reads the par, each for a stated reason: under ELL1/ELL1H
# PINT replaces a given ECC/OM by the values derived from EPS1/EPS2 and drops EDOT/OMDOT (value
# None); under DDK SINI is not the inclination (KIN is; ephemeris/binary_ddk.py)
STRICTER_THAN_PINT = {(m, k) for m in ("ELL1", "ELL1H") for k in ("ECC", "OM", "EDOT", "OMDOT")}
STRICTER_THAN_PINT |= {("DDK", "SINI")}
_BINARY_VALUES = dict(PBDOT="0", A1DOT="0", EPS1DOT="0", EPS2DOT="0", EDOT="0", OMDOT="0",
                      GAMMA="0", M2="0.2", SINI="0.9", DR="0", DTH="0", A0="0", B0="0",
                      H3="1e-7", H4="1e-8", STIGMA="0.1", NHARMS="7", KIN="60", KOM="30",
                      K96="1", T0="49148.58", TASC="49148.58", ECC="1e-5", OM="45",
                      EPS1="1e-6", EPS2="1e-6")


def _model_par(model):
    import re

    keep = ("PSRJ", "RAJ", "DECJ", "F0", "F1", "PEPOCH", "POSEPOCH", "PMRA", "PMDEC", "PB",
            "A1", "TASC", "EPS1", "EPS2", "TZRMJD", "TZRFRQ", "TZRSITE", "UNITS")
    lines = [ln for ln in J0218_PAR.read_text().splitlines() if ln.split()[:1]
             and ln.split()[0] in keep]
    text = "\n".join(lines) + f"\nBINARY {model}\n"
    if model in ("DD", "BT", "DDK"):
        text = re.sub(r"^TASC.*$", "T0 49148.58", text, flags=re.M)
        text = re.sub(r"^EPS1 .*$", "ECC 1e-5", text, flags=re.M)
        text = re.sub(r"^EPS2 .*$", "OM 45.0", text, flags=re.M)
    if model == "ELL1H":
        text += "H3 1e-7\n"
    if model == "DDK":
        text += "KIN 60\nKOM 30\nPX 1.0\n"
    return text


def test_binary_keys_accepted_as_pint_accepts_them():
    # reference: PINT 1.1.8's get_model on the same par text (its acceptance of each binary key
    # under each model); ours may be stricter only where STRICTER_THAN_PINT says why
    import io
    import warnings

    from loguru import logger
    from pint.models import get_model

    from ephemeris.par_keys import ParFileError
    from ephemeris.parfile import BINARY_MODEL_KEYS, ParFile
    from ephemeris.timing_model import TimingModel

    logger.remove()
    checked = 0
    for model in BINARY_MODEL_KEYS:
        for key, value in _BINARY_VALUES.items():
            base = _model_par(model)
            if any(ln.split()[0] == key for ln in base.splitlines() if ln.split()):
                continue
            text = base + f"{key} {value}\n"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    get_model(io.StringIO(text))
                    pint_ok = True
                except Exception:            # noqa: BLE001 -- PINT's refusals vary in type
                    pint_ok = False
            try:
                TimingModel(ParFile.parse(text, "x.par"))
                ours_ok, why = True, ""
            except ParFileError as exc:
                ours_ok, why = False, str(exc)
            checked += 1
            if (model, key) in STRICTER_THAN_PINT:
                assert pint_ok and not ours_ok and f"field {key}" in why, (model, key)
            else:
                assert ours_ok == pint_ok, (model, key, pint_ok, why)
                if not ours_ok:
                    assert f"field {key}" in why, (model, key, why)
    assert checked > 100


@pytest.mark.parametrize("cmd", ["toa", "template"])
def test_par_without_tzr_is_warned_about(tmp_path, capsys, cmd):
    # reference: the par text itself (its TZR* lines removed: no reference TOA); the same par
    # with its TZR lines: no warning
    par = tmp_path / "notzr.par"
    par.write_text("".join(ln for ln in J0218_PAR.read_text().splitlines(keepends=True)
                           if not ln.startswith("TZR")))
    for p, warned in ((par, True), (J0218_PAR, False)):
        argv = [cmd, "--events", str(NICER), "--par", str(p)]
        if cmd == "template":
            argv += ["--out", str(tmp_path / f"t{warned}.fourier")]
        capsys.readouterr()
        assert main(argv) == 0
        err = capsys.readouterr().err
        assert ("has no TZRMJD: phase zero is the model's PEPOCH term" in err) == warned, err
        if warned:
            assert err.count("no TZRMJD") == 1


@pytest.mark.parametrize("cmd,flags,expect", [
    ("toa", ["--energy-kev", "10", "1"], "--energy-kev 10 1: the band is [LO, HI)"),
    ("toa", ["--pi-range", "500", "100"], "--pi-range 500 100: the band is [LO, HI)"),
    ("template", ["--energy-kev", "2", "2"], "--energy-kev 2 2: the band is [LO, HI)"),
    ("toa", ["--min-weight", "0.5"], "--min-weight 0.5: only with --weight-column"),
    ("template", ["--min-weight", "0.5"], "--min-weight 0.5: only with --weight-column")])
def test_reversed_band_and_orphan_min_weight_are_refused(tmp_path, capsys, cmd, flags, expect):
    # reference: the help text: a band cut is [LO, HI) (empty when LO >= HI: every photon
    # dropped); --min-weight cuts on the --weight-column values (without one it did nothing)
    argv = [cmd, "--events", str(NICER), "--par", str(J0218_PAR)] + flags
    if cmd == "template":
        argv += ["--out", str(tmp_path / "t.fourier")]
    err = one_line_error(capsys, argv)
    assert expect in err


def test_step_s_without_oem_is_refused(capsys):
    # reference: the help text of --step-s ("with --oem: seconds between states"), the rule
    # --tof-days without --launch already follows
    err = one_line_error(capsys, ["trajectory", "--step-s", "100"])
    assert "--step-s: only with --oem" in err


def test_template_of_one_photon_is_refused(tmp_path, capsys):
    # reference: a standard error of a profile from n photons needs n >= 2 (one photon gave
    # sigma 0 and a RuntimeWarning, S/N inf); the limit is the TOA's MIN_PHOTONS_PER_TOA
    with fits.open(NICER) as h:
        ev = fits.BinTableHDU(h[1].data[:1], header=h[1].header)
        one = tmp_path / "one.evt"
        fits.HDUList([h[0].copy(), ev, h[2].copy()]).writeto(one)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        err = one_line_error(capsys, ["template", "--events", str(one), "--par",
                                      str(J0218_PAR), "--no-gti", "--out",
                                      str(tmp_path / "t.fourier")])
    assert "1 photons after the GTI/band/weight cuts: a template needs at least 20" in err


def test_launch_before_1960_note_says_before(capsys):
    # reference: the IERS leap-second table (astropy/ERFA) starts in 1960 (UTC's start): 1900 is
    # before it, not beyond it
    assert main(["trajectory", "--launch", "1900-01-01", "--json"]) == 0
    err = capsys.readouterr().err
    assert "before 1960 are before the leap-second table" in err and "beyond" not in err
