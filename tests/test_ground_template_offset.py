"""The zero point of a finite ground template (sim/ground/template_offset.py) and its place in the uploads.

References: the generating profiles are written out here with scipy.stats.vonmises from the
catalogue's component list (not `ephemeris.profiles`); a template that is that profile shifted
by a known phase must give back minus that phase (the expected log-likelihood is largest where
the template equals the profile: Gibbs' inequality). A finite template's delta is checked
against a brute-force ML fit (numpy grid search, Newton in the pulsed fraction) on 1e10
multinomial photons of the scipy profile. End to end, the flight's own estimator (from the
load document) times dwells of the scipy profile folded with the uploaded model: with the fix
the mean residual is consistent with 0, without it off by delta.
"""

import json

import numpy as np
import pytest
from scipy import stats

from ephemeris.constants import DAY_S
from ephemeris.pulsars import get_pulsar
from flightnav import interfaces as itf
from flightnav.toa import PulseTemplate, ToaEstimator
from sim.ground import template_offset as to
from sim.ground.templates import ground_template
from sim.scenario.specs import ground_spec, truth_spec

N_BINS = 16384


def _scipy_pdf(profile):
    """The profile's density per cycle from scipy's von Mises pdf (radians -> cycles)."""
    comps = [(c.centre, c.kappa, c.weight) for c in profile.components]
    total = sum(w for _, _, w in comps) + profile.constant

    def pdf(x):
        x = np.asarray(x, dtype=np.float64)
        out = np.full(x.shape, profile.constant)
        for mu, kappa, w in comps:
            ang = (2 * np.pi * (x - mu) + np.pi) % (2 * np.pi) - np.pi
            out = out + w * 2 * np.pi * stats.vonmises.pdf(ang, kappa)
        return out / total

    return pdf


def _bin_probabilities(pdf, shift, b, n_bins=N_BINS, sub=8):
    """P(photon in phase bin j) for q = b + (1 - b) pdf(x - shift): midpoints of sub-bins."""
    x = (np.arange(n_bins * sub) + 0.5) / (n_bins * sub)
    p = (b + (1 - b) * pdf(x - shift)).reshape(n_bins, sub).mean(axis=1)
    return p / p.sum()


@pytest.mark.parametrize("name,shift,b", [("J0437-4715", 0.0123, 0.0), ("J0437-4715", -0.2, 0.5),
                                           ("B1937+21", 0.37, 0.0), ("B1937+21", 0.0123, 0.5)])
def test_shifted_profile_gives_back_minus_its_shift(name, shift, b):
    """t(x) = p(x - s) sampled at k/4096: delta = -s (to 2e-6 cycles) at any unpulsed share."""
    pdf = _scipy_pdf(get_pulsar(name).profile)
    samples = pdf(np.arange(4096) / 4096 - shift)
    delta = to.phase_offset_cycles(to.template_function(samples), pdf, b)
    assert abs(delta + shift) < 2e-6, (delta, shift)


def test_flight_estimator_sign_matches_delta():
    """Which way a shifted template moves the flight's TOA: for t(x) = p(x - s) its theta on
    2e6 photons of p is -s (within 4 sigma), as is delta: the pulse looks early by s / F0."""
    prof = get_pulsar("J0437-4715").profile
    pdf, shift = _scipy_pdf(prof), 0.01
    est = ToaEstimator(PulseTemplate(pdf(np.arange(4096) / 4096 - shift)), max_events=16)
    rng = np.random.default_rng(11)
    res = est.estimate_histogram(rng.multinomial(2_000_000, _bin_probabilities(pdf, 0.0, 0.0)))
    assert res.ok
    assert abs(res.theta_cycles + shift) < 4 * res.sigma_theta_cycles
    assert res.theta_cycles < 0
    delta = to.phase_offset_cycles(to.template_function(est.template.evaluate(
        np.arange(4096) / 4096)), pdf)
    assert abs(delta + shift) < 2e-6


def _brute_force_ml(samples, counts):
    """(theta, sigma) of the ML fit of lambda = (1 - a) + a t(phi - theta) to binned counts:
    theta on a grid (a at each by Newton), a parabola through the best three grid points."""
    grid = np.arange(samples.size) / samples.size
    s = samples / samples.mean()
    centres = (np.arange(counts.size) + 0.5) / counts.size

    def profile_ll(thetas):
        g = np.interp((centres[None, :] - thetas[:, None]) % 1.0, grid, s, period=1.0) - 1.0
        a = np.full(len(thetas), 0.5)
        for _ in range(200):                   # Newton on the concave log-likelihood in a
            lam = 1.0 + a[:, None] * g
            d1 = np.sum(counts * g / lam, axis=1)
            d2 = -np.sum(counts * (g / lam) ** 2, axis=1)
            a_new = np.clip(a - d1 / d2, 1e-3, 0.999 / (1.0 - s.min()))
            done = np.max(np.abs(a_new - a)) < 1e-12
            a = a_new
            if done:
                break
        assert done, "brute-force ML: Newton in the pulsed fraction did not converge"
        return np.sum(counts * np.log1p(a[:, None] * g), axis=1)

    coarse = np.linspace(-0.02, 0.02, 401)
    c0 = coarse[int(np.argmax(profile_ll(coarse)))]
    h = 4e-6
    fine = c0 + h * np.arange(-30, 31)
    ll = profile_ll(fine)
    i = int(np.clip(np.argmax(ll), 1, len(fine) - 2))
    y0, y1, y2 = ll[i - 1], ll[i], ll[i + 1]
    curv = (y0 - 2 * y1 + y2) / h ** 2
    theta = fine[i] + 0.5 * h * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(theta), float(1.0 / np.sqrt(-curv))


@pytest.mark.parametrize("name,counts,b", [("J0437-4715", 20_000, 0.0),
                                           ("J0437-4715", 20_000, 0.42),
                                           ("B1937+21", 20_000, 0.6)])
def test_finite_template_delta_matches_a_brute_force_ml_fit(name, counts, b):
    """A finite ground template: delta equals the numpy ML fit on 1e10 photons of the true
    profile (plus a share b of uniform ones) within 4 sigma + 1e-6 cycles, and is itself
    well away from 0 (the test means something)."""
    prof = get_pulsar(name).profile
    pdf = _scipy_pdf(prof)
    tmpl = ground_template(prof, counts, np.random.default_rng(5))
    delta = to.phase_offset_cycles(to.template_function(tmpl.samples), pdf, b)
    rng = np.random.default_rng(6)
    photons = rng.multinomial(10_000_000_000, _bin_probabilities(pdf, 0.0, b))
    theta, sigma = _brute_force_ml(tmpl.samples, photons.astype(np.float64))
    print(f"{name} N={counts} b={b}: delta {delta:.3e}, brute force {theta:.3e} +- {sigma:.1e}")
    assert abs(delta - theta) < 4 * sigma + 1e-6
    assert abs(delta) > 10 * (4 * sigma + 1e-6)


def _dwell_residuals(scn, world, nav, name, uploads, rng, n_dwells=40, n_photons=5_000_000):
    """The flight estimator's theta (cycles) against the first upload of `name`, for dwells of
    photons from the scipy profile (plus the world's unpulsed share) folded with that model.
    Returns (mean, its sigma, the upload's stated phase sigma)."""
    from sim.truth.pulsars import FIT_ERROR_TIME_S

    i = scn.schedule.pulsars.index(name)
    item = next(it for it in uploads if isinstance(it, itf.TimingModelUpload) and it.pulsar == name)
    x = world.xray[name]
    src = x["flux_ph_cm2_s"] * x["pulsed_fraction"]
    bkg = world.instrument.background_ph_cm2_s() + x["flux_ph_cm2_s"] * (1 - x["pulsed_fraction"])
    b = bkg / (src + bkg)
    pdf = _scipy_pdf(world.pulsars[name].profile)
    # the flight's template; its mismatch test off: these dwells are 2000 times the real ones
    # (to average down to 1e-5 cycles), where a 2e4-count template's shape is told apart
    est = ToaEstimator(nav.toa[i].template, max_events=16, mismatch_bins=0)
    thetas, sigmas = [], []
    for k in range(n_dwells):
        t = item.valid_from + k * 0.4 * DAY_S
        _, f_model = item.model.phase(t)
        _, f_true = world.truths[name].phase(t)
        # a photon at true phase phi has model phase phi + d: the fold is q shifted by d
        d = (float(f_model) - float(f_true) + 0.5) % 1.0 - 0.5
        counts = rng.multinomial(n_photons, _bin_probabilities(pdf, d, b, sub=2))  # broad pulse
        res = est.estimate_histogram(counts)
        assert res.ok, res.reason
        thetas.append(res.theta_cycles)
        sigmas.append(res.sigma_theta_cycles)
    f0 = float(world.pulsars[name].f0_hz)
    c00 = item.covariance[0, 0] if item.covariance is not None else (FIT_ERROR_TIME_S["ms"]
                                                                      * f0) ** 2
    return float(np.mean(thetas)), float(np.sqrt(np.sum(np.square(sigmas))) / n_dwells), \
        float(np.sqrt(c00))


@pytest.mark.parametrize("source", ["truth_state", "ground_fit"])
def test_flight_residuals_against_the_upload_have_no_template_offset(source, monkeypatch):
    """End to end on J0437-4715 with a 2e4-count template (seed 1: delta = 2.1e-3 cycles, 12 us):
    40 dwells of 5e6 photons (the world's unpulsed share) timed by the flight's estimator with
    the template of the load document, folded with the first upload. With the fix the mean
    residual is within 4 sigma (its own and the upload's stated phase sigma) of 0; with the
    uploads of before (no offset: `run_template_offsets` returning {}) it is off by delta, more
    than 10 of those sigma from 0 and within 4 sigma of delta. (Fails on the code before.)"""
    from sim.ground import uplinks
    from sim.ground.flight_load import flight_load, make_navigator
    from sim.scenario.schema import load_default
    from sim.truth.world import build_world

    scn = load_default().replace(scenario={"days": 20.0, "seed": 1},
                                 truth={"template_counts": 20_000}, uploads={"source": source})
    world = build_world(truth_spec(scn))
    nav = make_navigator(json.loads(json.dumps(flight_load(ground_spec(scn), world))))
    name = "J0437-4715"
    delta = to.run_template_offsets(ground_spec(scn), world)[name]
    fixed = [it for _, it in uplinks.uplink_schedule(ground_spec(scn), world)]
    mean, sig, sig_up = _dwell_residuals(scn, world, nav, name, fixed, np.random.default_rng(2))
    tol = 4 * np.hypot(sig, sig_up)
    print(f"{source}: delta {delta:.3e}; residual mean with the fix {mean:.2e} +- {sig:.1e} "
          f"(upload {sig_up:.1e})")
    assert abs(mean) < tol
    monkeypatch.setattr(uplinks, "run_template_offsets", lambda ground, world: {})
    before = [it for _, it in uplinks.uplink_schedule(ground_spec(scn), world)]
    mean0, sig0, _ = _dwell_residuals(scn, world, nav, name, before, np.random.default_rng(2))
    print(f"{source}: without the fix {mean0:.3e} +- {sig0:.1e}")
    assert abs(mean0) > 10 * tol
    assert abs(mean0 - delta) < 4 * np.hypot(sig0, sig_up)


def test_templates_and_offsets_from_the_disk_cache_are_the_computed_ones(tmp_path, monkeypatch):
    """The ground templates and their offsets read back from `$XNAV_CACHE_DIR` (second world)
    are bit for bit those computed without the cache; another seed is another entry."""
    from types import SimpleNamespace

    from sim.ground.templates import run_ground_templates

    monkeypatch.setenv("XNAV_CACHE_DIR", str(tmp_path))
    names = ("J0437-4715", "B1937+21")

    def world():
        return SimpleNamespace(
            template_cache={}, pulsars={n: get_pulsar(n) for n in names},
            xray={n: {"flux_ph_cm2_s": 1e-4, "pulsed_fraction": 0.4} for n in names},
            instrument=SimpleNamespace(background_ph_cm2_s=lambda: 3e-5),
            extra_background_ph_cm2_s=0.0)

    ground = SimpleNamespace(template_counts=20_000, pulsars=names, seed=3)
    ref_t = run_ground_templates(ground, world(), use_cache=False)
    ref_o = to.run_template_offsets(ground, world(), use_cache=False)
    assert not any(tmp_path.rglob("*"))
    for _ in range(2):                                  # a miss that writes, then a hit
        w = world()
        got_o = to.run_template_offsets(ground, w)
        got_t = run_ground_templates(ground, w)
        assert got_o == ref_o and all(isinstance(v, float) for v in got_o.values())
        for n in names:
            for f in ("samples", "harmonics"):
                assert getattr(got_t[n], f).tobytes() == getattr(ref_t[n], f).tobytes()
            assert (got_t[n].n_kept, got_t[n].n_counts, got_t[n].n_background) == \
                   (ref_t[n].n_kept, ref_t[n].n_counts, ref_t[n].n_background)
    assert len(list((tmp_path / "ground_templates").iterdir())) == 1 + len(names)
    other = to.run_template_offsets(SimpleNamespace(template_counts=20_000, pulsars=names,
                                                    seed=4), world())
    assert other != ref_o
    assert len(list((tmp_path / "ground_templates").iterdir())) == 2 * (1 + len(names))
