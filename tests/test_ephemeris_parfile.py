"""The .par reader/writer: round trips, exact epochs, and clear errors on malformed files."""

from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ephemeris.parfile import (ParFile, ParFileError, deg_to_sexagesimal, mission_to_mjd_decimal,
                               sexagesimal_to_deg)
from ephemeris.pulsars import PAR_DIR, PULSAR_NAMES
from ephemeris.timescales import MissionTime

MINIMAL = """\
PSR      J0000+0000
RAJ      12:00:00.0
DECJ     +10:00:00.0
F0       100.0
PEPOCH   55000.0
"""


def test_every_catalogue_file_reads_and_round_trips(tmp_path):
    for name in PULSAR_NAMES:
        par = ParFile.read(PAR_DIR / f"{name}.par")
        assert par.name == name
        out = tmp_path / f"{name}.par"
        par.write(out)
        again = ParFile.read(out)
        assert again.same_values(par)
        assert [e.comment for e in again.entries.values()] == \
            [e.comment for e in par.entries.values()]


def test_high_precision_values_are_kept_exactly():
    par = ParFile.read(PAR_DIR / "J0218+4232.par")
    assert par["F0"] == "430.46106846816638281"
    assert par.get_decimal("F0") == Decimal("430.46106846816638281")
    # PEPOCH 49150.609999999999999 MJD -> exact seconds since J2000
    t = par.get_mjd("PEPOCH")
    seconds = (Decimal("49150.609999999999999") - Decimal("51544.5")) * 86400
    assert int(t.sec) + Decimal(float(t.frac)) == pytest.approx(seconds, abs=Decimal("1e-12"))


def test_fit_flag_uncertainty_and_fortran_exponent():
    par = ParFile.parse(MINIMAL + "F1  -4.33D-14  1  2.1D-22  # spin-down\nPX 0.15 0.02\n")
    e = par.entry("F1")
    assert (e.fit, e.uncertainty, e.comment) == ("1", "2.1D-22", "spin-down")
    assert par.get_float("F1") == -4.33e-14
    assert par.entry("PX").fit is None and par.entry("PX").uncertainty == "0.02"


def test_missing_required_field_names_it():
    text = MINIMAL.replace("F0       100.0\n", "")
    with pytest.raises(ParFileError, match=r"bad\.par: field F0: missing required field"):
        ParFile.parse(text, source="bad.par")


def test_bad_number_names_file_line_and_field():
    text = MINIMAL.replace("F0       100.0", "F0       1o0.0")
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text, source="bad.par")
    assert (err.value.source, err.value.line, err.value.key) == ("bad.par", 4, "F0")
    assert "bad number '1o0.0'" in str(err.value)
    assert str(err.value).startswith("bad.par, line 4: field F0:")


def test_unknown_binary_model():
    text = MINIMAL + "BINARY T2\nPB 1.0\nA1 1.0\nT0 55000\n"
    with pytest.raises(ParFileError, match=r"line 6: field BINARY: unknown binary model 'T2'"):
        ParFile.parse(text, source="bad.par")


def test_binary_model_missing_parameter():
    text = MINIMAL + "BINARY ELL1\nPB 1.0\nA1 1.0\nTASC 55000\nEPS1 0\n"
    with pytest.raises(ParFileError, match=r"field EPS2: missing, required by binary model ELL1"):
        ParFile.parse(text, source="bad.par")


@pytest.mark.parametrize("line, reason", [
    ("RAJ 25:00:00", "right ascension"),
    ("DECJ +10:61:00", "minutes and seconds"),
    ("UNITS TAI", "not supported"),
    ("TYPE xx", "'ms' or 'fd'"),
    ("F2", "no value given"),
    ("PX 0.1 1 0.01 extra", "unexpected extra tokens"),
])
def test_other_malformed_lines(line, reason):
    key = line.split()[0]
    lines = [ln for ln in MINIMAL.splitlines() if not ln.startswith(key + " ")]
    with pytest.raises(ParFileError, match=reason):
        ParFile.parse("\n".join(lines + [line]) + "\n", source="bad.par")


def test_duplicate_key_and_eccentricity_range():
    with pytest.raises(ParFileError, match="given twice"):
        ParFile.parse(MINIMAL + "F0 101.0\n")
    with pytest.raises(ParFileError, match=r"eccentricity 1.5 outside"):
        ParFile.parse(MINIMAL + "BINARY DD\nPB 1\nA1 1\nT0 55000\nECC 1.5\nOM 0\n")


def test_foreign_free_form_lines_are_kept_verbatim():
    text = MINIMAL + ("T2EFAC -f L-wide_PUPPI 2.597\nT2EFAC -f S-wide_ASP 1.438  # per backend\n"
                      "JUMP -fe Rcvr1_2 -0.000009556 1 0.000000003\nCLK TT(BIPM2015)\n")
    par = ParFile.parse(text)
    assert par["CLK"] == "TT(BIPM2015)"
    assert len(par.extra_lines) == 3 and par.extra_lines[1].endswith("# per backend")
    again = ParFile.parse(par.to_text())
    assert again.same_values(par) and again.extra_lines == par.extra_lines


def test_missing_file_is_a_parfile_error(tmp_path):
    with pytest.raises(ParFileError, match="file not found"):
        ParFile.read(tmp_path / "nope.par")


def test_missing_or_non_utf8_text_files_are_the_readers_own_errors(tmp_path):
    """.par files and profile templates share one reader (ephemeris.text_files): a missing or
    non-UTF-8 file is a ParFileError / ProfileFileError naming the file, not an OSError."""
    from ephemeris.profiles import ProfileFileError, PulseProfile

    latin1 = tmp_path / "latin1.txt"
    latin1.write_bytes("PSR J0000+0000 caf\xe9\n".encode("latin-1"))
    with pytest.raises(ParFileError, match="not UTF-8 text"):
        ParFile.read(latin1)
    with pytest.raises(ProfileFileError, match="nope.prof: profile template file not found"):
        PulseProfile.read(tmp_path / "nope.prof")
    with pytest.raises(ProfileFileError, match="latin1.txt: profile template not UTF-8 text"):
        PulseProfile.read(latin1)


numbers = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(f0=st.floats(1e-3, 2e3), f1=st.floats(-1e-8, 1e-8), px=numbers,
       mjd=st.decimals(min_value=40000, max_value=70000, places=15),
       ra_deg=st.floats(0.0, 359.999), dec_deg=st.floats(-89.9, 89.9),
       comment=st.text(alphabet=st.characters(blacklist_categories=("Cc", "Cs"),
                                              blacklist_characters="#\n\r"), max_size=30))
def test_write_then_read_gives_the_same_values(f0, f1, px, mjd, ra_deg, dec_deg, comment):
    par = ParFile.parse(MINIMAL)
    par.set("F0", f0, comment=comment).set("F1", f1).set("PX", px, uncertainty=0.5, fit="1")
    par.set("PEPOCH", mjd).set("RAJ", deg_to_sexagesimal(ra_deg, hours=True))
    par.set("DECJ", deg_to_sexagesimal(dec_deg, hours=False))
    again = ParFile.parse(par.to_text())
    assert again.same_values(par)
    assert again.get_float("F0") == f0 and again.get_float("F1") == f1
    assert again.get_float("PX") == px
    assert again.get_decimal("PEPOCH") == mjd
    assert again.entry("F0").comment == comment.strip()
    assert sexagesimal_to_deg(again["RAJ"], hours=True) == pytest.approx(ra_deg, abs=1e-9)
    assert sexagesimal_to_deg(again["DECJ"], hours=False) == pytest.approx(dec_deg, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(sec=st.integers(-2_000_000_000, 2_000_000_000), frac=st.floats(0.0, 0.999999))
def test_epoch_mjd_round_trip_below_a_picosecond(sec, frac):
    t = MissionTime(np.int64(sec), frac)
    par = ParFile.parse(MINIMAL).set("PEPOCH", mission_to_mjd_decimal(t))
    back = ParFile.parse(par.to_text()).get_mjd("PEPOCH")
    d_sec, d_frac = back.diff_parts(t)
    assert abs(float(d_sec) + float(d_frac)) < 1e-12
