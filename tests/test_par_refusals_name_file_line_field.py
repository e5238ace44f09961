"""Every .par refusal of the reader's checks names the file, the line and the field, in one line.

Truth: the error-message spec (README "Inputs we refuse": refused in one line naming the file
and the field; "Timing models": refused with file, line and key) in ParFileError's documented
form "<file>, line <n>: field <key>: <reason>" ("<file>: field <key>: ..." for a field that is
missing, which has no line). The line is counted here, in the test's own text, as the line on
which the named key is written; the reasons are the checks' documented rules (a bound orbit has
0 <= e < 1, sin i is in [0, 1], |ELAT| and |DECJ| <= 90 deg, PB and FB0 are positive, ...).
"""

from __future__ import annotations

import pytest

from ephemeris.parfile import ParFile, ParFileError

EQUATORIAL = "PSR J1000+2000\nRAJ 10:00:00.0\nDECJ +20:00:00.0\nF0 100.0\nPEPOCH 58000\n"
ECLIPTIC = "PSR J1000+2000\nELONG 150.0\nELAT 10.0\nF0 100.0\nPEPOCH 58000\n"
BT = "BINARY BT\nPB 1.5\nA1 2.0\nT0 58000\nECC 0.1\nOM 10\n"
DD = "BINARY DD\nPB 1.5\nA1 2.0\nT0 58000\nECC 0.1\nOM 10\n"
ELL1H = "BINARY ELL1H\nPB 1.5\nA1 2.0\nTASC 58000\nEPS1 0\nEPS2 0\nH3 1e-7\n"


def _line_of(text, key, value=None):
    """1-based line on which `key` is written (with `value`, when given), counted in the text."""
    for n, ln in enumerate(text.splitlines(), 1):
        tokens = ln.split()
        if tokens[:1] == [key] and (value is None or tokens[1:2] == [value]):
            return n
    raise AssertionError(f"{key} not in the text")


def _refusal(text):
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text, source="bad.par")
    return err.value


def _set(text, key, value):
    """The text with `key`'s line replaced by `key value`."""
    return "".join(f"{key} {value}\n" if ln.split()[:1] == [key] else ln + "\n"
                   for ln in text.splitlines())


# (text, the key named, the key whose line it is (None: no line), the reason, whole)
CASES = [
    (_set(EQUATORIAL, "DECJ", "+91:00:00.0"), "DECJ", "DECJ",
     "declination +91:00:00.0 out of range"),
    (_set(EQUATORIAL, "DECJ", "-90:00:00.1"), "DECJ", "DECJ",
     "declination -90:00:00.1 out of range"),
    (_set(EQUATORIAL, "RAJ", "24:00:00.0"), "RAJ", "RAJ", "right ascension 24:00:00.0 out of range"),
    (_set(ECLIPTIC, "ELAT", "90.5"), "ELAT", "ELAT", "ecliptic latitude 90.5 out of range"),
    (_set(ECLIPTIC, "ELAT", "-91"), "ELAT", "ELAT", "ecliptic latitude -91 out of range"),
    (ECLIPTIC.replace("ELAT 10.0\n", ""), "ELAT", None,
     "missing: an ecliptic position needs ELONG and ELAT (or LAMBDA and BETA)"),
    (ECLIPTIC.replace("ELONG 150.0\n", ""), "ELONG", None,
     "missing: an ecliptic position needs ELONG and ELAT (or LAMBDA and BETA)"),
    (EQUATORIAL.replace("PSR J1000+2000\n", ""), "PSR", None,
     "missing required field (PSR or PSRJ)"),
    (EQUATORIAL + "EPHVER 5\n", "UNITS", "EPHVER",
     "missing: EPHVER 5 without UNITS is a TEMPO2 TCB file (only TDB is supported; give UNITS "
     "TDB if the file is TDB)"),
    (EQUATORIAL + "A1 2.0\n", "A1", "A1", "binary parameter given but no BINARY model"),
    (EQUATORIAL + "TASC 58000\n", "TASC", "TASC", "binary parameter given but no BINARY model"),
    (EQUATORIAL + _set(BT, "PB", "-1.5"), "PB", "PB", "must be positive"),
    (EQUATORIAL + _set(BT, "PB", "0"), "PB", "PB", "must be positive"),
    (EQUATORIAL + BT.replace("PB 1.5", "FB0 -7.7e-6"), "FB0", "FB0", "must be positive"),
    (EQUATORIAL + BT.replace("PB 1.5", "FB0 0.0"), "FB0", "FB0", "must be positive"),
    (EQUATORIAL + _set(BT, "ECC", "1.0"), "ECC", "ECC", "eccentricity 1.0 outside [0, 1)"),
    (EQUATORIAL + _set(BT, "ECC", "-0.1"), "ECC", "ECC", "eccentricity -0.1 outside [0, 1)"),
    (EQUATORIAL + DD + "SINI 1.5\n", "SINI", "SINI", "1.5 outside [0, 1]"),
    (EQUATORIAL + DD + "SINI -0.5\n", "SINI", "SINI", "-0.5 outside [0, 1]"),
    (EQUATORIAL + ELL1H + "M2 0.2\n", "M2", "M2",
     "not allowed with ELL1H (Shapiro delay from H3 with H4 or STIGMA)"),
    (EQUATORIAL + ELL1H + "SINI 0.9\n", "SINI", "SINI",
     "not allowed with ELL1H (Shapiro delay from H3 with H4 or STIGMA)"),
    (EQUATORIAL + ELL1H + "STIGMA 0.5\nH4 1e-8\n", "H4", "H4",
     "not allowed with ELL1H (Shapiro delay from H3 with H4 or STIGMA)"),
    (EQUATORIAL + BT.replace("T0 58000\n", ""), "T0", "BINARY", "missing, required by binary "
     "model BT"),
    (EQUATORIAL + BT.replace("PB 1.5\n", ""), "PB", "BINARY",
     "missing, required by binary model BT (PB or FB0)"),
    (EQUATORIAL + "WAVE1 1e-4 1e-4\n", "WAVE_OM", None, "missing: WAVE terms need WAVE_OM"),
    (EQUATORIAL + "WAVE_OM 0.1\n", "WAVE1", None, "missing: WAVE_OM given but no WAVE1"),
]


@pytest.mark.parametrize("text,key,line_key,reason", CASES,
                         ids=[f"{c[1]}-{i}" for i, c in enumerate(CASES)])
def test_the_refusal_is_one_line_with_file_line_field_and_reason(text, key, line_key, reason):
    err = _refusal(text)
    line = None if line_key is None else _line_of(text, line_key)
    where = "bad.par" if line is None else f"bad.par, line {line}"
    assert (err.source, err.line, err.key) == ("bad.par", line, key)
    assert str(err) == f"{where}: field {key}: {reason}"


def test_an_accessor_on_a_field_that_is_no_number_names_its_line():
    par = ParFile.parse(EQUATORIAL, source="ok.par")
    for get in (par.get_float, par.get_decimal):
        with pytest.raises(ParFileError) as err:
            get("PSR")
        assert str(err.value) == "ok.par, line 1: field PSR: bad number 'J1000+2000'"


def test_a_missing_field_asked_for_is_named_upper_case_without_a_line():
    par = ParFile.parse(EQUATORIAL, source="ok.par")
    with pytest.raises(ParFileError) as err:
        par.entry("f7")
    assert (err.value.line, err.value.key) == (None, "F7")
    assert str(err.value) == "ok.par: field F7: missing"
    assert par.get_float("F7") is None and par.get_float("F7", 2.5) == 2.5
    assert par.get_decimal("F7") is None and str(par.get_decimal("F7", "1.5")) == "1.5"


def test_a_verbatim_line_is_read_as_a_number_only_when_it_is_one():
    # reference: TEMPO's Fortran D exponent (4.33D0 is 4.33); `DM 4.33 1 0.001` is kept
    # verbatim (DM is irrelevant to X-ray phase) but the ground's TZR conversion needs its value
    par = ParFile.parse(EQUATORIAL + "DM 4.33D0 1 0.001\n", source="ok.par")
    assert par.get_float_any_line("DM") == 4.33
    assert par.get_float_any_line("DMEPOCH", 7.0) == 7.0
    assert par.get_float_any_line("F0") == 100.0               # a modelled field: its entry
    bad = ParFile.parse(EQUATORIAL + "DM abc 1 0.001\n", source="bad.par")
    with pytest.raises(ParFileError) as err:
        bad.get_float_any_line("DM")
    assert str(err.value) == "bad.par: field DM: bad number 'abc'"


def test_a_tzr_epoch_without_its_site_is_refused_at_the_tzrmjd_line():
    # reference: TEMPO/PINT's TZR reference is an arrival time at a site (TZRMJD, TZRSITE,
    # TZRFRQ): without the site the epoch cannot be placed, so it is refused, not guessed
    from ephemeris.timing_model import TimingModel

    text = EQUATORIAL + "TZRMJD 58000.1\nTZRFRQ inf\n"
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(text, source="bad.par"))
    assert str(err.value) == "bad.par, line 6: field TZRSITE: missing: TZRMJD needs TZRSITE"


@pytest.mark.parametrize("extra, key, line, reason", [
    ("GLEP_1 57900\nGLF0D_1 1e-8\n", "GLF0D_1", 7, "a decaying glitch term needs a non-zero GLTD_1"),
    ("GLEP_1 57900\nGLF0D_1 1e-8\nGLTD_1 0\n", "GLF0D_1", 7,
     "a decaying glitch term needs a non-zero GLTD_1"),
    ("WAVE_OM 0.01\nWAVE1 1e-4 1e-4\nWAVE3 1e-4 1e-4\n", "WAVE3", None,
     "WAVE terms must run WAVE1..WAVEn without gaps, got [1, 3]"),
])
def test_glitch_and_wave_refusals_of_the_timing_model(extra, key, line, reason):
    # reference: a decaying glitch term GLF0D exp(-t / GLTD) needs its time constant (TEMPO2,
    # PINT); WAVE harmonics are numbered 1..n (TEMPO2's WAVE_OM series)
    from ephemeris.timing_model import TimingModel

    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(EQUATORIAL + extra, source="bad.par"))
    where = "bad.par" if line is None else f"bad.par, line {line}"
    assert str(err.value) == f"{where}: field {key}: {reason}"


@pytest.mark.parametrize("equatorial_key, value", [("PMRA", "1.0"), ("PMDEC", "-2.0"),
                                                   ("RAJ", "10:00:00.0")])
def test_an_equatorial_field_in_an_ecliptic_file_is_refused_as_mixed(equatorial_key, value):
    # reference: PINT 1.1.8 refuses astrometry given both ways (README "Timing models"); the
    # refusal names the first ecliptic field's line and lists every field involved
    text = ECLIPTIC + f"{equatorial_key} {value}\n"
    err = _refusal(text)
    assert str(err) == (f"bad.par, line 2: field ELONG: ecliptic and equatorial astrometry mixed "
                        f"({equatorial_key}, ELONG, ELAT)")


@pytest.mark.parametrize("extra, key, line, reason", [
    ("F1\n", "F1", 6, "no value given"),
    ("WAVE_OM 0.1\nWAVE1 1e-4\n", "WAVE1", 7, "needs two values (sine and cosine amplitudes, s)"),
    ("F1 -1e-15 1 2e-21 3e-21\n", "F1", 6, "unexpected extra tokens '2e-21 3e-21'"),
    ("F1 -1e-15 1 big\n", "F1", 6, "uncertainty 'big' is not a number"),
])
def test_a_line_that_is_not_key_value_fit_uncertainty_is_refused_whole(extra, key, line, reason):
    # reference: TEMPO's line layout KEY VALUE [FIT] [UNCERTAINTY], WAVEn with two values
    err = _refusal(EQUATORIAL + extra)
    assert str(err) == f"bad.par, line {line}: field {key}: {reason}"
