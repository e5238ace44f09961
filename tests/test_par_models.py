"""New timing-model terms in use: the flight timing-model manager, ground uploads (rebased),
recordings and the apparent frequency, each against PINT (independent implementation) at
barycentric TDB TOAs; and the catalogue's distance from the parallax.

PINT runs offline (sim.ground.par_pint.setup_pint_offline: DE421 from the local file)."""

import math
from pathlib import Path

import numpy as np
import pytest

from ephemeris.constants import DAY_S, KPC_M
from ephemeris.parfile import ParFile
from ephemeris.pulsars import PAR_DIR, load_catalogue
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel

pytest.importorskip("pint")
from flightnav.status import MeasCode, UplinkCode
from sim.ground import par_pint  # noqa: E402

PROBES = Path(__file__).parent / "data" / "par_probes"


@pytest.fixture(scope="module", autouse=True)
def _pint():
    par_pint.setup_pint_offline()


def _epochs(start_mjd, end_mjd, n=40, seed=3):
    days = np.sort(np.random.default_rng(seed).uniform(start_mjd, end_mjd, n))
    whole = np.floor(days)
    return whole.astype(np.int64), days - whole


def _pint_phase(path, mjd_int, mjd_frac):
    k, f, f0 = par_pint.pint_phase(Path(path).read_text(), mjd_int, mjd_frac)
    return k, f, f0


def _wrapped_ns(k1, f1, k2, f2, f0):
    d = (np.asarray(k1, dtype=np.float64) - k2) + (f1 - f2)
    return np.max(np.abs(d - np.rint(d))) / f0 * 1e9


def test_timing_manager_carries_glitch_terms():
    """A Crab model with a glitch, uploaded through the flight manager, predicts PINT's phase
    after the glitch (the manager holds the TimingModel object, so its glitch terms)."""
    from flightnav import interfaces as itf
    from flightnav.config import TimingConfig
    from flightnav.timing_manager import TimingModelManager

    path = PROBES / "crab_glitch.par"
    model = TimingModel(ParFile.read(path))
    assert model.glitches is not None
    glep = model.glitches.epochs[0]
    mgr = TimingModelManager(["B0531+21"], ["fd"], TimingConfig(), lambda i, age: 1e-6)
    up = itf.TimingModelUpload("B0531+21", model, glep + 1.0 * DAY_S, glep + 1.0 * DAY_S,
                               glep + 2.5 * DAY_S)
    assert mgr.submit(up) == UplinkCode.OK
    mgr.advance(float((glep + 1.5 * DAY_S).to_seconds()))
    code, current, _, _, _ = mgr.check(0, float((glep + 2.0 * DAY_S).to_seconds()))
    assert code == MeasCode.ACCEPTED and current is model
    mjd = par_pint.span_epochs(ParFile.read(path))   # spans both sides of the glitch
    t = MissionTime.from_mjd(*mjd)
    k, f = current.phase(t)
    k_p, f_p, f0 = _pint_phase(path, *mjd)
    assert _wrapped_ns(k, f, k_p, f_p, f0) < 1.0
    # without the glitch the same epochs after GLEP are off by far more than 1 us
    bare = TimingModel(ParFile.parse(par_pint.without_feature(path.read_text())))
    kb, fb = bare.phase(t)
    assert _wrapped_ns(kb, fb, k_p, f_p, f0) > 1e3


@pytest.mark.parametrize("name", ["glitches.par", "spin_f3_f12.par", "wave.par", "tzr_ssb.par"])
def test_rebased_upload_keeps_pint_phase(name):
    """Ground uploads re-express the model at a new epoch: the fractional phase must stay
    PINT's (glitches and WAVE terms have absolute epochs; a TZR reference absorbs the shift)."""
    path = PROBES / name
    model = TimingModel(ParFile.read(path))
    up = model.rebased(MissionTime.from_mjd(58100, 0.3))
    mjd = _epochs(58050, 58150)
    k, f = up.phase(MissionTime.from_mjd(*mjd))
    k_p, f_p, f0 = _pint_phase(path, *mjd)
    assert _wrapped_ns(k, f, k_p, f_p, f0) < 1.0


@pytest.mark.parametrize("name", ["glitches.par", "wave.par", "ell1h_h4.par", "fb_orbit.par"])
def test_recording_round_trip_keeps_the_terms(name):
    """Recordings store a model as .par text (sim.loop.closed_loop): re-read, it still equals PINT."""
    from sim.loop.closed_loop import model_from_text, model_to_text

    path = PROBES / name
    again = model_from_text(model_to_text(TimingModel(ParFile.read(path))))
    mjd = _epochs(57600, 58400)
    k, f = again.phase(MissionTime.from_mjd(*mjd))
    k_p, f_p, f0 = _pint_phase(path, *mjd)
    assert _wrapped_ns(k, f, k_p, f_p, f0) < 1.0


@pytest.mark.parametrize("name, h_s, tol_hz", [
    ("glitches.par", 200.0, 1e-9), ("wave.par", 200.0, 1e-9), ("spin_f3_f12.par", 200.0, 1e-9),
    ("bt.par", 10.0, 2e-8)])   # BT: the Doppler (0.02 Hz) curves within +-200 s
def test_frequency_is_pints_phase_rate(name, h_s, tol_hz):
    """frequency_hz against PINT's phase difference over +-200 s (PINT's long-double MJD,
    ~0.3 ns, limits that rate to ~2e-10 Hz; the WAVE probe's own frequency term is 3.6e-9 Hz)."""
    path = PROBES / name
    model = TimingModel(ParFile.read(path))
    mjd_i, mjd_f = _epochs(57850, 58400, n=10)
    h_d = h_s / DAY_S
    kp, fp, _ = _pint_phase(path, mjd_i, mjd_f + h_d)
    km, fm, _ = _pint_phase(path, mjd_i, mjd_f - h_d)
    rate = ((kp - km) + (fp - fm)) / (2.0 * h_s)
    ours = model.frequency_hz(MissionTime.from_mjd(mjd_i, mjd_f))
    assert np.max(np.abs(ours - rate)) < tol_hz


def test_catalogue_distance_from_parallax():
    """PX wins over DIST_KPC where PX > 0 (1/PX kpc); DIST_KPC only where PX is 0."""
    for name, psr in load_catalogue().items():
        px = psr.par.get_float("PX", 0.0)
        want = KPC_M / px if px > 0 else psr.par.get_float("DIST_KPC") * KPC_M
        assert psr.distance_m == pytest.approx(want, rel=1e-15), name
    assert load_catalogue()["J0030+0451"].distance_kpc == pytest.approx(1 / 3.08)


@pytest.mark.parametrize("name", ["J0437-4715", "J0030+0451", "B1937+21"])
def test_catalogue_astrometry_and_phase_agree_with_pint(name):
    """The shipped files: flight SSB delay (direction, proper motion, PX distance) and SSB
    phase against PINT to 1 ns."""
    path = PAR_DIR / f"{name}.par"
    astro = par_pint.compare_astrometry(path, n=20)
    phase = par_pint.compare_ssb_phase(path, n=40)
    assert astro["max_delay_error_ns"] < 1.0 and phase["max_phase_error_ns"] < 1.0
    assert math.isfinite(load_catalogue()[name].distance_m)


@pytest.mark.parametrize("dm", [None, "25.0", "25.0 1 0.003", "25.0 0.003"])
def test_geocentre_tzr_without_pint_matches_pints_conversion(dm):
    # "DM 25.0 1 0.003" (fit flag and error, the usual layout) is kept as a verbatim line: it
    # lost the whole 0.05 s DM delay before, status ok; PINT reads every layout
    """sim.ground.tzr (DE421, astropy, flight barycentring formula) against PINT's own TZR TOA
    phase: the two converted SSB references agree to 1 ns."""
    from sim.ground.tzr import geocentre_tzr_to_ssb

    text = (PROBES / "tzr_geocentre.par").read_text()
    if dm:
        text = text.replace("TZRFRQ         0 ", "TZRFRQ         1400.0 ") + f"DM {dm}\n"
    par = ParFile.parse(text, source="geo.par")
    ours = geocentre_tzr_to_ssb(par).get_mjd("TZRMJD")
    pint_ref = par_pint.convert_tzr_with_pint(par).get_mjd("TZRMJD")
    assert abs(float(ours - pint_ref)) < 1e-9
