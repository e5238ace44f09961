""".par files PINT reads are read right here, and what PINT refuses is refused here too.

Truth: PINT (pint-pulsar, offline) reading the same text; our SSB phase against PINT's at
barycentric TDB TOAs over the span (`benchmarks/parfiles.py`'s method, tolerance 1 ns; these
agree to ~0.001-0.1 ns). Each accepted form is checked against PINT, and each case where PINT
moves the phase by the feature is shown to matter (so a reader that dropped it would fail)."""

import io
import shutil
from pathlib import Path

import numpy as np
import pytest

from ephemeris.par_keys import LIMITS, overridden_limits
from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel
from sim.cli import main

pytest.importorskip("pint")

import importlib.util  # noqa: E402

from sim.ground import par_pint  # noqa: E402
from sim.ground.toa_pipeline import ground_reference  # noqa: E402

_spec = importlib.util.spec_from_file_location(
    "bench_parfiles", Path(__file__).resolve().parents[1] / "benchmarks" / "parfiles.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

PROBES = Path(__file__).resolve().parent / "data" / "par_probes"
REAL = Path(__file__).resolve().parent / "data" / "real"
TOL_NS = 1.0
BASE = """PSR J1000+2000
RAJ 10:00:00.000
DECJ +20:00:00.00
POSEPOCH 58000
PEPOCH 58000
START 57500
FINISH 58500
UNITS TDB
"""


def _pint_reads(text) -> bool:
    from pint.models import get_model

    par_pint.setup_pint_offline()
    try:
        get_model(io.StringIO(text))
    except Exception:  # PINT refuses it (its own error classes, ValueError, ...)
        return False
    return True


def _agree(path, n=60):
    rec = bench.evaluate_file(Path(path), n_epochs=n, effects=False)
    assert rec["status"] == "agree", rec
    assert rec["max_phase_error_ns"] <= TOL_NS and rec["max_astrometry_error_ns"] <= TOL_NS, rec
    return rec


@pytest.mark.parametrize("name", ["negative_px.par", "zero_a1dot2.par", "orbwave.par",
                                  "tcb_units.par"])
def test_probe_that_was_refused_agrees_with_pint(name):
    _agree(PROBES / name)


def test_nonzero_a1dot2_is_still_refused_by_name():
    text = (PROBES / "zero_a1dot2.par").read_text().replace("A1DOT2         0.0",
                                                             "A1DOT2         1e-20")
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text)
    assert err.value.key == "A1DOT2"


def test_a_pint_written_dd_file_with_zero_a1dot2_reads_back(tmp_path):
    """PINT writes `A1DOT2 0.0` in its DD output: its own as_parfile() reads here and agrees."""
    from pint.models import get_model

    par_pint.setup_pint_offline()
    text = par_pint.pint_text((PROBES / "zero_a1dot2.par").read_text())
    written = get_model(io.StringIO(text)).as_parfile()
    path = tmp_path / "pint_written.par"
    path.write_text(written)
    _agree(path)


@pytest.mark.parametrize("mix", [
    "ELONG 150.0\nELAT 10.0\n",             # both positions
    "PMELONG 3.0\nPMELAT -2.0\n",           # equatorial position, ecliptic proper motion
    "ECL IERS2010\n",                       # equatorial position with an obliquity
])
def test_mixed_ecliptic_and_equatorial_lines_are_refused_as_pint_refuses_them(mix):
    """PINT 1.1.8 refuses every mixture (two astrometry components): so do we, by name."""
    text = BASE + "F0 100.0\n" + mix
    assert not _pint_reads(text)
    with pytest.raises(ParFileError, match="ecliptic and equatorial astrometry mixed"):
        ParFile.parse(text)


def test_accreting_pulsar_spin_up_loads_and_agrees_with_pint(tmp_path):
    """NGC 300 ULX-1 (P 31.6 s, Pdot -5.6e-7 s/s: F1 = +5.6e-10 Hz/s) and a spin-up ten times
    faster, inside the population limit; the old 1e-8 Hz/s bound is no longer the limit."""
    for f1 in ("5.6e-10", "3e-8"):
        path = tmp_path / f"ulx_{f1}.par"
        path.write_text(BASE + f"F0 0.0316\nF1 {f1}\nF2 -1e-17\n")
        _agree(path)


def test_a_limit_is_moved_by_name_and_the_file_then_agrees_with_pint(tmp_path, capsys):
    path = tmp_path / "fast.par"
    path.write_text(BASE + "F0 0.05\nF1 4e-7\n")
    with pytest.raises(ParFileError, match=r"F1.*--par-limit F1=LOW:HIGH"):
        ParFile.read(path)
    assert main(["par", "check", str(path)]) == 1
    capsys.readouterr()
    with overridden_limits({"F1": (None, 1e-6)}):
        _agree(path)
    assert main(["par", "check", str(path), "--par-limit", "F1=-1e-6:1e-6"]) == 0
    assert "loads" in capsys.readouterr().out
    # the override is for that command only
    with pytest.raises(ParFileError):
        ParFile.read(path)


def test_every_limit_has_a_name_and_a_bad_flag_is_one_line(tmp_path, capsys):
    assert {"F0", "F1", "MJD", "WAVE", "PB", "A1", "M2", "GLF1", "GLF0", "ORBWAVE"} <= set(LIMITS)
    path = tmp_path / "p.par"
    path.write_text(BASE + "F0 100.0\n")
    for bad in ("F9=1:2", "F1=1", "F1=a:b", "F1=2:1"):
        assert main(["par", "check", str(path), "--par-limit", bad]) == 2
        err = capsys.readouterr().err
        assert "--par-limit" in err and len(err.strip().splitlines()) == 1


def test_par_convert_output_is_read_by_pint_and_overwrites_an_existing_file(tmp_path, capsys):
    src = PROBES / "tzr_observatory.par"
    out = tmp_path / "converted.par"
    out.write_text("old\n")
    assert main(["par", "convert", str(src), "--out", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    assert "old" not in text
    assert not any("#" in ln and not ln.lstrip().startswith("#") for ln in text.splitlines())
    assert _pint_reads(text)                       # PINT refused `TZRMJD ... # comment`
    converted = ParFile.read(out)
    assert converted["TZRSITE"] == "@" and TimingModel(converted).has_absolute_phase
    # the converted file's absolute phase is PINT's (from the original file), to 1 ns
    par = ParFile.read(src)
    mjd_int, mjd_frac = par_pint.span_epochs(par, 40)
    k_p, f_p, f0 = par_pint.pint_phase(src.read_text(), mjd_int, mjd_frac)
    from ephemeris.timescales import MissionTime
    k, f = TimingModel(converted).phase(MissionTime.from_mjd(mjd_int, mjd_frac))
    d = (k - k_p) + (f - f_p)
    assert np.max(np.abs(d)) / f0 * 1e9 < TOL_NS


def test_ssb_reference_at_a_radio_frequency_is_converted_for_xnav_toa():
    """TZRSITE @ at 1400 MHz with DM: `xnav toa` asked for `par convert`; the ground pipeline now
    converts it (PINT) and the phases are PINT's absolute phases."""
    path = PROBES / "tzr_ssb_dm.par"
    par = ParFile.read(path)
    with pytest.raises(ParFileError, match="convert it on the ground"):
        TimingModel(par)
    model = TimingModel(ground_reference(par))
    mjd_int, mjd_frac = par_pint.span_epochs(par, 40)
    k_p, f_p, f0 = par_pint.pint_phase(path.read_text(), mjd_int, mjd_frac)
    from ephemeris.timescales import MissionTime
    k, f = model.phase(MissionTime.from_mjd(mjd_int, mjd_frac))
    assert np.max(np.abs((k - k_p) + (f - f_p))) / f0 * 1e9 < TOL_NS
    # and ignoring the dispersion at 1400 MHz would be seen: it moves PINT's phase by > 1 us
    k_0, f_0, _ = par_pint.pint_phase(path.read_text().replace("TZRFRQ         1400.0",
                                                               "TZRFRQ         inf"),
                                      mjd_int, mjd_frac)
    shift = (k_p - k_0) + (f_p - f_0)
    assert np.max(np.abs(shift - np.rint(shift))) / f0 > 1e-6


def test_xnav_toa_at_a_radio_frequency_ssb_reference_runs(tmp_path, capsys):
    par = (REAL / "PSR_J0218+4232.par").read_text().replace("TZRFRQ         0.0",
                                                            "TZRFRQ         1400.0")
    path = tmp_path / "j0218_1400.par"
    path.write_text(par)
    events = REAL / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
    assert main(["toa", "--events", str(events), "--par", str(path), "--json"]) == 0
    assert '"toas"' in capsys.readouterr().out


def test_orbit_with_events_not_at_the_spacecraft_is_refused_by_name(tmp_path, capsys):
    events = REAL / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
    orbit = REAL / "lat_spacecraft_weekly_w323_p202_v001.fits"
    code = main(["toa", "--events", str(events), "--par", str(REAL / "PSR_J0218+4232.par"),
                 "--orbit", str(orbit)])
    err = capsys.readouterr().err
    assert code == 2 and "--orbit" in err and "TIMEREF SOLARSYSTEM" in err
    assert len(err.strip().splitlines()) == 1


def test_tcb_ecliptic_ell1_fb_file_agrees_with_pint(tmp_path):
    """TCB with ecliptic astrometry, an ELL1 orbit by FB0/FB1 and a DM line kept verbatim."""
    text = ("PSR J1000+2000\nELONG 150.2\nELAT -12.5\nPMELONG 4.0\nPMELAT -7.0\nPX 1.1\n"
            "ECL IERS2010\nPOSEPOCH 58000\nPEPOCH 58000\nSTART 57500\nFINISH 58500\nUNITS TCB\n"
            "F0 311.49341784442\nF1 -1.6e-15\nDM 15.0 1 0.001\nBINARY ELL1\n"
            "FB0 1.1e-5\nFB1 -3e-22\nA1 1.9\nTASC 58000.2\nEPS1 1e-5\nEPS2 -2e-5\n"
            "EPS1DOT 1e-3\nM2 0.2\nSINI 0.95\n")
    path = tmp_path / "tcb_ell1.par"
    path.write_text(text)
    _agree(path)
    # PINT's TCB and TDB readings of the same numbers differ by far more than 1 ns
    par = ParFile.read(path)
    mjd_int, mjd_frac = par_pint.span_epochs(par, 30)
    k1, f1, f0 = par_pint.pint_phase(text, mjd_int, mjd_frac)
    k2, f2, _ = par_pint.pint_phase(text.replace("UNITS TCB", "UNITS TDB"), mjd_int, mjd_frac)
    d = (k1 - k2) + (f1 - f2)
    assert np.max(np.abs(d - np.rint(d))) / f0 > 1e-6


def test_tcb_file_with_a_term_without_a_rule_is_refused_by_name():
    text = BASE.replace("UNITS TDB", "UNITS TCB") + ("F0 100\nBINARY ELL1\nPB 0.8\nA1 5\n"
                                                     "TASC 58000.1\nEPS1 0\nEPS2 0\n"
                                                     "ORBWAVE_OM 1e-7\nORBWAVE_EPOCH 58000\n"
                                                     "ORBWAVEC0 1e-5\nORBWAVES0 1e-5\n")
    with pytest.raises(ParFileError, match="UNITS TCB: no TCB-to-TDB rule"):
        ParFile.parse(text)


def test_orbwave_on_an_fb_orbit_agrees_with_pint(tmp_path):
    text = (PROBES / "orbwave.par").read_text().replace(
        "PB             0.8\n", "FB0 1.4467592592592593e-05\nFB1 -2e-21\n")
    path = tmp_path / "orbwave_fb.par"
    path.write_text(text)
    _agree(path)


def test_real_par_files_still_agree_with_pint(tmp_path):
    for name in ("PSR_J0218+4232.par", "J0030+0451_post.par"):
        shutil.copy(REAL / name, tmp_path / name)
        _agree(tmp_path / name, n=40)
