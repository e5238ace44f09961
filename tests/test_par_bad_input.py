"""Bad .par input: a clear ParFileError naming file, line and key (never a traceback), and the
valid-but-unusual forms (Fortran D exponents, fit flags and uncertainties) accepted.

Truth values are TEMPO's documented conventions (D exponents are numbers; UNITS takes TDB or
TCB); `xnav par check` is run in-process and must give one line on stderr."""

from decimal import Decimal

import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel
from sim.cli import main

BASE = """PSR J1000+2000
RAJ 10:00:00.0
DECJ +20:00:00.0
F0 100.0 1 1e-12
PEPOCH 58000
"""


def _error(text):
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(text, source="bad.par"))
    return err.value


@pytest.mark.parametrize("extra, key, line, reason", [
    ("F1\n", "F1", 6, "no value given"),                                   # truncated
    ("WAVE_OM 0.1\nWAVE1 1e-4\n", "WAVE1", 7, "needs two values"),          # truncated pair
    ("GLEP_1\n", "GLEP_1", 6, "no value given"),
    ("F0 101.0\n", "F0", 6, "given twice (first on line 4)"),              # duplicate
    ("ELAT 10\nLAMBDA 20\nBETA 30\n", "ELAT", 8, "given twice"),           # alias duplicate
    ("F1 -1e-15x\n", "F1", 6, "bad number '-1e-15x'"),                     # non-numeric
    ("GLF0_1 fast\nGLEP_1 58000\n", "GLF0_1", 6, "bad number"),
    ("WAVE_OM 0.1\nWAVE1 1e-4 abc\n", "WAVE1", 7, "bad numbers"),
    ("F1 -1e-15 1 big\n", "F1", 6, "uncertainty 'big' is not a number"),
    ("BINARY T2\nPB 1\nA1 1\nT0 58000\n", "BINARY", 6, "unknown binary model 'T2'"),
    ("BINARY DDK\nPB 1\nA1 1\nT0 58000\nECC 0.1\nOM 1\n", "KIN", 6,
     "missing, required by binary model DDK"),
    ("UNITS TAI\n", "UNITS", 6, "time units 'TAI' not supported"),
    ("TZRMJD 58000.1\nTZRSITE @\nTZRFRQ fast\n", "TZRFRQ", 8, "bad frequency"),
    ("ECL IERS2099\n", "ECL", 6, "unknown ecliptic obliquity"),
    ("PMELONG 3.0\n", "PMELONG", 6, "ecliptic and equatorial astrometry mixed"),
    ("F13 1e-100\n", "F13", 6, "spin derivatives above F12"),
    ("IFUNC1 58000 0.1 0.0\n", "IFUNC1", 6, "IFUNC"),
    ("PWEP_1 58000\n", "PWEP_1", 6, "piecewise spin-down"),
    ("SOMETHING 1.0\n", "SOMETHING", 6, "unknown key"),
    ("GLF0_1 1e-7\n", "GLEP_1", 6, "GLF0_1 needs its epoch"),
])
def test_error_names_file_line_and_key(extra, key, line, reason):
    err = _error(BASE + extra)
    assert (err.source, err.key) == ("bad.par", key)
    assert err.line == line, str(err)
    assert reason in str(err)
    assert str(err).startswith(f"bad.par, line {line}: field {key}:")


def test_missing_position_says_what_is_accepted():
    err = _error(BASE.replace("RAJ 10:00:00.0\n", "").replace("DECJ +20:00:00.0\n", ""))
    assert err.key == "RAJ" and "ELONG/ELAT" in str(err) and "LAMBDA/BETA" in str(err)


def test_unsupported_units_says_what_is_accepted_and_whose_conversion_tcb_gets():
    # reference: README "Timing models": UNITS TCB files are converted to TDB on reading as
    # PINT's convert_tcb_tdb converts them; the refusal of any other scale says so, in one line
    err = _error(BASE + "UNITS TT\n")
    assert (err.key, err.line) == ("UNITS", 6)
    assert str(err) == ("bad.par, line 6: field UNITS: time units 'TT' not supported (TDB, or "
                        "TCB: converted to TDB on reading, as PINT converts it)")


def test_fortran_d_exponents_are_numbers():
    d = TimingModel(ParFile.parse(BASE + "F1 -1.25D-15 1 2.0D-21\nF2 3.0d-26\n"))
    e = TimingModel(ParFile.parse(BASE + "F1 -1.25E-15\nF2 3.0e-26\n"))
    assert d.f1 == -1.25e-15 and d.f2 == 3.0e-26
    assert d.par.get_decimal("F1") == Decimal("-1.25E-15")
    assert d.par.entry("F1").fit == "1" and d.par.entry("F1").uncertainty == "2.0D-21"
    assert e.par.get_decimal("F2") == d.par.get_decimal("F2")


def test_fit_flags_and_uncertainties_on_new_keys_parse():
    par = ParFile.parse(BASE + "GLEP_1 57900 1 0.5\nGLF0_1 1.0D-7 1 2e-10\n"
                        "WAVE_OM 0.0125 0\nWAVE1 1e-4 -2e-4\nJUMP -fe L-wide 1e-5 1 1e-7\n")
    assert par.entry("GLF0_1").uncertainty == "2e-10" and par.entry("WAVE_OM").fit == "0"
    assert par["WAVE1"] == "1e-4 -2e-4"
    again = ParFile.parse(par.to_text())
    assert again.same_values(par)


@pytest.mark.parametrize("body, fragment", [
    ("UNITS TAI\n", "line 6: field UNITS: time units 'TAI' not supported"),
    ("F0 1.0\n", "line 6: field F0: given twice"),
    ("BINARY BTX\nPB 1\nA1 1\nT0 58000\n", "line 6: field BINARY: unknown binary model"),
])
def test_cli_gives_one_line_never_a_traceback(tmp_path, capsys, body, fragment):
    path = tmp_path / "bad.par"
    path.write_text(BASE + body)
    code = main(["par", "check", str(path)])
    out, err = capsys.readouterr()
    assert code == 1 and "Traceback" not in out + err
    assert fragment in out.splitlines()[0]


def test_cli_missing_file_is_one_line(tmp_path, capsys):
    code = main(["par", "check", str(tmp_path / "none.par")])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("replace, key, reason", [
    ("F0 100.0 1 1e-12", "F0", "is not a finite number"),      # F0 1e400 overflows to inf
    ("PEPOCH 58000", "PEPOCH", "outside 15020 .. 85000"),      # an epoch no clock could give
    ("F0 100.0 1 1e-12", "F0", "outside (0, 2000] Hz"),
    ("F0 100.0 1 1e-12", "F1", "above 1e-07 Hz/s"),
])
def test_unphysical_values_are_refused_by_name(replace, key, reason):
    """Corrupted values (found by benchmarks/fuzz.py) are refused, not turned into inf or a
    model no pulsar has: limits from the fastest known pulsar (716 Hz) and the largest |F1|
    known (accreting pulsars, ~1e-9 Hz/s), with margin."""
    new = {("F0", "is not a finite number"): "F0 1e400",
           ("PEPOCH", "outside 15020 .. 85000"): "PEPOCH 1e30",
           ("F0", "outside (0, 2000] Hz"): "F0 5000.0",
           ("F1", "above 1e-07 Hz/s"): "F0 100.0\nF1 1e10"}[(key, reason)]
    err = _error(BASE.replace(replace, new))
    assert err.key == key and reason in err.reason


@pytest.mark.parametrize("kind", ["directory", "fifo"])
@pytest.mark.parametrize("argv", [["par", "check"], ["par", "convert", "--out", "OUT"],
                                  ["toa", "--events", "EVENTS", "--par"]])
def test_a_par_that_is_not_a_regular_file_is_one_line_not_a_traceback_or_a_hang(
        tmp_path, capsys, kind, argv):
    """A directory or a FIFO given as the .par file: refused before it is opened (a FIFO would
    block the read for ever), one line naming it, exit 2."""
    import os

    par = tmp_path / "model.par"
    if kind == "directory":
        par.mkdir()
    else:
        os.mkfifo(par)
    events = "tests/data/real/J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
    args = [str(tmp_path / "out.par") if a == "OUT" else events if a == "EVENTS" else a
            for a in argv]
    assert main(args + [str(par)] if argv[0] == "toa" else argv[:2] + [str(par)] + args[2:]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a regular file" in err[0] and str(par) in err[0], err


def test_tempo_comment_after_a_tab_and_a_byte_order_mark_read_as_the_file_without_them():
    # "C<TAB>..." was refused as an unknown key C, and a BOM made the first key '\ufeffPSRJ'
    from ephemeris.parfile import ParFile

    base = "PSRJ J0000+0000\nRAJ 00:00:00\nDECJ 00:00:00\nF0 100\nPEPOCH 58000\n"
    plain = ParFile.parse(base)
    for text in ("C\tCLK UTC(NIST)\n" + base, "\ufeff" + base, base + "C\tcomment at the end\n"):
        par = ParFile.parse(text)
        assert par.keys() == plain.keys() and par.same_values(plain)


def test_a_huge_unknown_key_is_named_in_a_short_line(tmp_path, capsys):
    # a 10 MB token as a key was echoed whole: a 10 MB "one-line" error (20 MB from par check)
    from sim.cli import main

    p = tmp_path / "big.par"
    p.write_text("PSRJ J0\nRAJ 00:00:00\nDECJ 00:00:00\nF0 100\nPEPOCH 58000\n" + "X" * 10**6
                 + " 1\n")
    main(["par", "check", str(p)])
    out = capsys.readouterr()
    assert len(out.out) + len(out.err) < 2000 and "(1000000 chars)" in out.out + out.err
