"""Real event files through our pipeline vs PINT (the independent implementation).

Truth: PINT (pint.event_toas / pint.fermi_toas + TimingModel.phase) for photon phases and .tim
residuals; scipy.optimize on the unbinned likelihood of PINT's phases for the TOA offset.
Data: tests/data/real (PINT's test data; NICER and Fermi-LAT public observations).
"""

from __future__ import annotations

import logging
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

pint = pytest.importorskip("pint")
# PINT loads the 6973 geocentred photons in about 30 s: the module takes about 2 minutes.
pytestmark = pytest.mark.slow

DATA = Path(__file__).parent / "data" / "real"
J0030_PAR = DATA / "J0030+0451_post.par"
J0218_PAR = DATA / "PSR_J0218+4232.par"
TEMPLATE = DATA / "templateJ0030.3gauss"
FT2 = DATA / "lat_spacecraft_weekly_w323_p202_v001.fits"
CASES = {
    "nicer_bary": (DATA / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt", J0218_PAR, None, None),
    "fermi_local": (DATA / "J0030+0451_w323_ft1weights.fits", J0030_PAR, FT2, "PSRJ0030+0451"),
    "fermi_geo": (DATA / "J0030+0451_P8_15.0deg_239557517_458611204_ft1weights_GEO_wt.gt.0.4.fits",
                  J0030_PAR, None, "PSRJ0030+0451"),
}
SPAN_S = {"nicer_bary": 8000.0, "fermi_local": None, "fermi_geo": 365.25 * 86400.0}


def _pint_offline():
    from sim.truth.pint_offline import setup_pint_offline

    warnings.filterwarnings("ignore")
    setup_pint_offline()


def _pint_toas(case):
    """PINT's TOAs of every photon (no GPS/BIPM clock files: offline, and none apply here)."""
    from pint.event_toas import get_event_TOAs
    from pint.fermi_toas import get_Fermi_TOAs
    from pint.observatory.satellite_obs import get_satellite_observatory

    path, _, orbit, weight = CASES[case]
    if case == "nicer_bary":
        toas = get_event_TOAs(str(path), "nicer", ephem="DE421", planets=False)
    else:
        if orbit is not None:
            get_satellite_observatory("Fermi", str(orbit), overwrite=True, apply_gps2utc=False)
        toas = get_Fermi_TOAs(str(path), weightcolumn=weight, fermiobs="Fermi", ephem="DE421",
                              planets=False)
    return toas


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    """(name, our PhotonPhases, PINT model, PINT phase int, PINT phase frac)."""
    _pint_offline()
    from pint.models import get_model

    from sim.formats.ogip_events import read_events
    from sim.formats.orbit import read_orbit
    from sim.ground.toa_pipeline import photon_phases

    name = request.param
    path, par, orbit, weight = CASES[name]
    events = read_events(path, weight_column=weight, apply_gti=False)
    ours = photon_phases(events, par, read_orbit(orbit) if orbit else None)
    model = get_model(str(par))
    toas = _pint_toas(name)
    assert len(toas) == len(events)
    ph = model.phase(toas, abs_phase=True)   # absolute: both sides count from the TZR TOA
    return name, ours, model, np.asarray(ph.int.value, float), np.asarray(ph.frac.value, float)


def test_photon_phases_within_10ns_of_pint(case):
    """Every photon's phase (incl. its integer cycle) equals PINT's to <= 10 ns of time."""
    name, ours, model, pint_int, pint_frac = case
    f0 = model.F0.value
    d = (ours.phase_int - pint_int) + (ours.phase_frac - pint_frac)
    max_ns = float(np.max(np.abs(d))) / f0 * 1e9
    print(f"{name}: {len(d)} photons, max |phase difference| {max_ns:.3f} ns")
    assert max_ns <= 10.0


def _template_density(name, ours):
    """The template as a plain function (the Gaussian one written out here from the file)."""
    if name == "nicer_bary":
        from sim.formats.templates import profile_from_phases

        return profile_from_phases(ours.phase_frac, None, 8)
    from sim.formats.templates import read_gauss_template

    return read_gauss_template(TEMPLATE)


def _gauss_file_density(phase):
    vals = {}
    for line in TEMPLATE.read_text().splitlines():
        if "=" in line:
            k, v = line.split("=")
            vals[k.strip()] = float(v.split("+/-")[0])
    out = np.full(np.shape(phase), vals["const"])
    total = vals["const"]
    for i in (1, 2, 3):
        mu, fwhm, amp = vals[f"phas{i}"], vals[f"fwhm{i}"], vals[f"ampl{i}"]
        sig = fwhm / (2 * math.sqrt(2 * math.log(2)))
        for wrap in range(-3, 4):
            out = out + amp * np.exp(-0.5 * ((phase - mu - wrap) / sig) ** 2) / (
                sig * math.sqrt(2 * math.pi))
        total += amp
    return out / total


def test_toas_within_0p1_sigma_of_independent_fit(case):
    """Our TOA offset theta (flight estimator, or weighted variant for Fermi) vs scipy's
    maximum of the unbinned likelihood on PINT's phases with the same template."""
    from scipy.optimize import minimize_scalar

    from sim.ground.toa_pipeline import estimate_toas, span_indices

    name, ours, model, _, pint_frac = case
    tpl = _template_density(name, ours)
    density = tpl.density if name == "nicer_bary" else _gauss_file_density
    recs = estimate_toas(ours, tpl, span_s=SPAN_S[name])
    fine = np.arange(65536) / 65536
    worst = 0.0
    w_all = ours.events.weights
    for rec, idx in zip(recs, span_indices(ours.ssb_tdb, SPAN_S[name])):
        if not math.isfinite(rec["theta_cycles"]):
            continue
        ph = pint_frac[idx]
        w = np.ones_like(ph) if w_all is None else w_all[idx]

        def neg(x):
            g = 1.0 - x[1] * w + x[1] * w * density(ph - x[0])
            return np.inf if np.any(g <= 0) else -float(np.sum(np.log(g)))

        th0 = rec["theta_cycles"]
        # start from a fine scan so that the independent fit finds its own maximum
        scan = np.linspace(th0 - 0.02, th0 + 0.02, 401)
        start = scan[int(np.argmin([neg([t, rec["pulsed_fraction"]]) for t in scan]))]
        # the same model and parameter space: nested Brent searches,
        # a profiled out for each theta, then theta over a bracket around the scan's best
        # flight estimator: a up to 0.999 / (1 - min f) (the intensity stays positive);
        # weighted variant: a up to 1
        a_max = 1.0 if w_all is not None else 0.999 / (1.0 - np.min(density(fine)))

        def profile(th):
            inner = minimize_scalar(lambda a: neg([th, a]), bounds=(0.0, a_max),
                                    method="bounded", options={"xatol": 1e-10})
            return inner.fun

        step = scan[1] - scan[0]
        opt = minimize_scalar(profile, bounds=(start - 2 * step, start + 2 * step),
                              method="bounded", options={"xatol": 1e-10})
        opt.x = [opt.x]
        diff = (rec["theta_cycles"] - opt.x[0] + 0.5) % 1.0 - 0.5
        n_sigma = abs(diff) / rec["sigma_cycles"]
        worst = max(worst, n_sigma)
        print(f"{name} span {rec['span_start_mjd'][:9]}: theta {rec['theta_cycles']:.6f} vs "
              f"{opt.x[0]:.6f} cycles, sigma {rec['sigma_cycles']:.4g}, diff {n_sigma:.4f} sigma")
    assert worst < 0.1


@pytest.mark.parametrize("name", ["nicer_bary", "fermi_geo"])
def test_tim_round_trip_through_pint(name, tmp_path):
    """PINT reads our .tim; its residuals (against the same par) equal ours to < 10 ns."""
    _pint_offline()
    from pint.models import get_model
    from pint.residuals import Residuals
    from pint.toa import get_TOAs

    from sim.formats.ogip_events import read_events
    from sim.formats.templates import profile_from_phases, read_gauss_template
    from sim.formats.tim import read_tim, write_tim
    from sim.ground.toa_pipeline import estimate_toas, photon_phases

    path, par, orbit, weight = CASES[name]
    phot = photon_phases(read_events(path, weight_column=weight), par)
    tpl = (profile_from_phases(phot.phase_frac, None, 8) if name == "nicer_bary"
           else read_gauss_template(TEMPLATE))
    recs = [r for r in estimate_toas(phot, tpl, span_s=SPAN_S[name]) if r["status"] == "ok"]
    tim = tmp_path / "out.tim"
    assert write_tim(tim, recs) == len(recs) >= 1
    back = read_tim(tim)
    from ephemeris.parfile import mission_to_mjd_decimal

    assert len(back) == len(recs)
    for r, b in zip(recs, back):      # our reader gets back what we wrote, to 1e-16 d (9 ps)
        assert abs(b.mjd - mission_to_mjd_decimal(r["toa"])) <= 1e-16
    model = get_model(str(par))
    # both sides use the file's TZR absolute phase (ours converted on the ground)
    toas = get_TOAs(str(tim), model=model, ephem="DE421", planets=False, include_bipm=False)
    res = Residuals(toas, model, use_abs_phase=True, subtract_mean=False, track_mode="nearest")
    theirs = np.asarray(res.time_resids.to_value("s"))
    ours = np.array([r["residual_s"] for r in recs])
    diff_ns = np.abs(theirs - ours) * 1e9
    print(f"{name}: {len(recs)} TOAs, max |PINT - ours| residual {diff_ns.max():.3f} ns, "
          f"sigma {min(r['sigma_us'] for r in recs):.2f} us or more")
    assert diff_ns.max() < 10.0
    np.testing.assert_allclose(np.asarray(toas.get_errors().to_value("us")),
                               [r["sigma_us"] for r in recs], rtol=1e-6)


def test_ecliptic_par_with_proper_motion_phases_as_pint(tmp_path):
    """The same J0030+0451 model written by PINT in ecliptic coordinates (ELONG/ELAT,
    PMELONG/PMELAT): our photon phases equal PINT's of that file to <= 10 ns (reading only
    PMRA/PMDEC, they were up to 0.2 ms off with status ok)."""
    _pint_offline()
    from pint.models import get_model

    from sim.formats.ogip_events import read_events
    from sim.ground.toa_pipeline import photon_phases

    path, par, orbit, weight = CASES["fermi_geo"]
    model = get_model(str(par)).as_ECL()
    assert model.PMELONG.value != 0.0 and model.PMELAT.value != 0.0
    ecl_par = tmp_path / "J0030_ecliptic.par"
    ecl_par.write_text(model.as_parfile())
    events = read_events(path, weight_column=weight, apply_gti=False)
    ours = photon_phases(events, ecl_par, None)
    ph = get_model(str(ecl_par)).phase(_pint_toas("fermi_geo"), abs_phase=True)
    d = (ours.phase_int - np.asarray(ph.int.value, float)) + (ours.phase_frac
                                                              - np.asarray(ph.frac.value, float))
    assert float(np.max(np.abs(d))) / model.F0.value * 1e9 <= 10.0
