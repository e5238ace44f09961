"""The flight estimator's errors on faint dwells (`sim.analysis.lincov_toa_errors`) and their use
in the covariance analysis: each test names its independent reference.

* the simulation against a direct Monte Carlo of the flight estimator on photons from another
  sampler (`sim.ground.templates.draw_profile_phases`: the profile's von Mises components
  sampled exactly, not the template's table) and another seed;
* the high-count limit against the Cramer-Rao bound: where detection is certain (where the
  analysis keeps the Fisher sigma) the error variance and the stated sigma^2 are the Fisher
  variance;
* `dwell_noise` against hand derivations: in a world where each error is what the estimator
  states, R_v = R_f (the analysis's "true = filter" invariant) and R_f the harmonic mean; the
  gate's pass fraction on Gaussian errors is scipy's chi-square(1) probability; gross outliers
  are gated out;
* the analysis against the stored closed-loop Monte Carlo (`benchmarks/lincov_mc/`): the
  filter's own sigma reproduced within 15 %.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ephemeris.pulsars import load_catalogue
from flightnav.toa import PulseTemplate, ToaEstimator
from sim.analysis import lincov_toa_errors as lte
from sim.analysis.lincov_toa import fisher_sigma_cycles

C = 299_792_458.0


def _template(name):
    prof = load_catalogue()[name].profile
    return prof, PulseTemplate.from_function(prof.evaluate, n=4096)


def _direct_mc(prof, tmpl, n_src, n_bkg, trials, seed):
    """The flight estimator on photons from the exact profile sampler, at a random offset."""
    from sim.ground.templates import draw_profile_phases

    rng = np.random.default_rng(seed)
    est = ToaEstimator(tmpl, max_events=10_000)
    err, sig = [], []
    for _ in range(trials):
        ns, nb = rng.poisson(n_src), rng.poisson(n_bkg)
        off = rng.random()
        ph = np.concatenate([draw_profile_phases(prof, ns, rng) + off, rng.random(nb)])
        if ph.size == 0:
            continue
        r = est.estimate_phases(ph)
        if r.ok:
            err.append((r.theta_cycles - off + 0.5) % 1.0 - 0.5)
            sig.append(r.sigma_theta_cycles)
    return np.array(err), np.array(sig)


def _mean_and_sd(x):
    return float(np.mean(x)), float(np.std(x) / math.sqrt(len(x)))


@pytest.mark.slow      # ~13 s of CPU: 9000 dwells through the flight estimator
def test_faint_dwell_simulation_against_a_direct_monte_carlo_of_the_estimator():
    """B1821-24 at 10.5 source photons (the 2.5e4 s dwell): accepted fraction, the error's core
    variance (|e| < 0.05 cycle: the wrong-peak locks at 0.1-0.5 cycle are what the gate removes)
    and the mean stated sigma^2, each within 4 combined standard errors of the direct Monte
    Carlo; and the effect the analysis now models is there: the stated sigma^2 well below the
    Fisher variance at the expected counts, the actual error above the stated sigma."""
    prof, tmpl = _template("B1821-24")
    n_src, n_bkg = 10.5, 47.0
    sim = lte.simulated_dwell_errors(tmpl, n_src, n_bkg, 6000, np.random.default_rng(3))
    e_mc, s_mc = _direct_mc(prof, tmpl, n_src, n_bkg, 3000, seed=97)
    p_sim, p_mc = sim.accepted_fraction, e_mc.size / 3000
    sd_p = math.sqrt(p_sim * (1 - p_sim) * (1 / 6000 + 1 / 3000))
    assert abs(p_sim - p_mc) <= 4 * sd_p, (p_sim, p_mc, sd_p)
    core_sim = sim.error_cycles[np.abs(sim.error_cycles) < 0.05] ** 2
    core_mc = e_mc[np.abs(e_mc) < 0.05] ** 2
    for a, b in ((core_sim, core_mc), (sim.stated_sigma_cycles ** 2, s_mc ** 2)):
        (ma, sa), (mb, sb) = _mean_and_sd(a), _mean_and_sd(b)
        assert abs(ma - mb) <= 4 * math.hypot(sa, sb), (ma, mb, sa, sb)
    f2 = fisher_sigma_cycles(tmpl, n_src, n_bkg) ** 2
    assert np.mean(sim.stated_sigma_cycles ** 2) < 0.75 * f2     # selection: stated R below
    assert np.mean(core_sim) > 1.15 * np.mean(sim.stated_sigma_cycles ** 2)   # error above it
    assert np.mean(np.abs(sim.error_cycles) > 0.1) > 0.002       # the wrong-peak locks exist


def test_where_detection_is_certain_the_estimator_is_at_the_fisher_bound():
    """B1937+21 at 35 source photons (its 2.5e4 s dwell: detection certain, so the analysis
    keeps the Fisher sigma): the simulated error variance and mean stated sigma^2 over the
    Fisher variance within 4 standard errors of 1 (sd of a variance ratio ~ sqrt(2 / n); the
    stated sigma^2 scatters less: its own standard error)."""
    from sim.analysis.lincov_toa import detection_certain

    _, tmpl = _template("B1937+21")
    n_src, n_bkg = 35.1, 52.5
    assert detection_certain(tmpl, n_src, n_bkg)
    sim = lte.simulated_dwell_errors(tmpl, n_src, n_bkg, 2000, np.random.default_rng(5))
    f2 = fisher_sigma_cycles(tmpl, n_src, n_bkg) ** 2
    n = sim.error_cycles.size
    assert n > 0.99 * 2000
    assert abs(np.var(sim.error_cycles) / f2 - 1) < 4 * math.sqrt(2 / n)
    m, sd = _mean_and_sd(sim.stated_sigma_cycles ** 2 / f2)
    assert abs(m - 1) < max(4 * sd, 0.05), (m, sd)   # 5 %: the fitted fraction's own bias


def _gaussian_samples(rng, n, s_lo, s_hi, trials):
    s = rng.uniform(s_lo, s_hi, n)
    return lte.EstimatorErrors(rng.normal(0.0, s), s, trials)


def test_dwell_noise_is_the_filter_when_the_errors_are_what_the_estimator_states():
    """Errors N(0, s_i^2) with s_i spread by 3x, a gate too wide to act: p is the accepted
    fraction, R_f the harmonic mean of R_i (by hand), R_v = R_f to the sampling error."""
    rng = np.random.default_rng(8)
    err = _gaussian_samples(rng, 200_000, 1e-3, 3e-3, 400_000)
    f0, other = 300.0, 1e4
    p, r_f, r_v = lte.dwell_noise(err, f0, other, other, 0.0, 0.0, gate_threshold=1e12)
    r_i = (C / f0 * err.stated_sigma_cycles) ** 2 + other
    assert p == pytest.approx(0.5, abs=1e-9)
    assert r_f == pytest.approx(1.0 / np.mean(1.0 / r_i), rel=1e-9)
    assert r_v == pytest.approx(r_f, rel=0.02)     # sd of the weighted mean square ~0.4 %


def test_gate_pass_fraction_is_the_chi_square_probability_and_removes_outliers():
    """Gaussian errors at their stated sigma, the true prediction error as the filter's: the
    pass fraction is scipy's chi2(1).cdf(threshold); 1 % of errors at 0.3 cycle (a wrong peak)
    are gated out, leaving R_v as without them."""
    from scipy.stats import chi2

    rng = np.random.default_rng(9)
    s = np.full(100_000, 2e-3)
    e = rng.normal(0.0, s)
    f0 = 300.0
    hph = 4.0 * (C / f0 * 2e-3) ** 2
    thr = float(chi2.ppf(0.997, 1))
    base = lte.EstimatorErrors(e, s, 100_000)
    p, r_f, r_v = lte.dwell_noise(base, f0, 0.0, 0.0, hph, hph, thr)
    assert p == pytest.approx(0.997, abs=0.001)
    bad = e.copy()
    bad[:1000] = 0.3
    p2, _, r_v2 = lte.dwell_noise(lte.EstimatorErrors(bad, s, 100_000), f0, 0.0, 0.0, hph, hph,
                                  thr)
    assert p2 == pytest.approx(0.99 * p, abs=0.002)
    assert r_v2 == pytest.approx(r_v, rel=0.03)


def test_estimator_errors_are_cached_and_seeded_from_their_inputs(tmp_path, monkeypatch):
    """The same inputs give the same samples, from disk in a second process's stead."""
    monkeypatch.setenv("XNAV_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(lte, "_ERRORS_CACHE", {})
    _, tmpl = _template("B1821-24")
    a = lte.estimator_errors(tmpl, 10.5, 47.0, trials=300)
    files = list((tmp_path / lte.ERRORS_CACHE_SUBDIR).glob("*.npy"))
    assert len(files) == 1
    monkeypatch.setattr(lte, "_ERRORS_CACHE", {})
    b = lte.estimator_errors(tmpl, 10.5, 47.0, trials=300)
    np.testing.assert_array_equal(a.error_cycles, b.error_cycles)
    np.testing.assert_array_equal(a.stated_sigma_cycles, b.stated_sigma_cycles)


MC_DIR = Path(__file__).resolve().parents[1] / "benchmarks" / "lincov_mc"


@pytest.mark.slow
@pytest.mark.parametrize("variant, changes", [
    ("default", {}), ("dwell_25k", {"schedule": {"dwell_s": 2.5e4}})])
def test_the_analysis_reproduces_the_closed_loop_filters_own_sigma(variant, changes):
    """The analysis's filter sigma (the estimator model: its stated R) against the mean of the
    flight filter's position variance over the 60 stored closed-loop runs (seeds 31-90, made by
    `benchmarks/lincov_mc_reference.py`): median ratio within 15 % and >= 95 % of the cycles
    within 15 % (the benchmark's column, before this model 1.016 and 99.3 % on dwell_25k)."""
    from sim.analysis.lincov import run_lincov
    from sim.analysis.lincov_inputs import build_inputs
    from sim.analysis.lincov_products import pos_sigma_m
    from sim.scenario import schema

    sets = [json.loads(p.read_text()) for p in (MC_DIR / f"{variant}.json",
                                                 MC_DIR / "seeds_61_90" / f"{variant}.json")]
    n = np.array([len(m["seeds"]) for m in sets], float)
    k = min(len(m["mean_filter_var_m2"]) for m in sets)
    var = sum(w * np.asarray(m["mean_filter_var_m2"][:k]) for w, m in zip(n, sets)) / n.sum()
    scn = schema.load_default()
    scn = scn.replace(**changes) if changes else scn
    res = run_lincov(build_inputs(scn, ephemeris_errors=True, toa_model="estimator"))
    ratio = pos_sigma_m(res.P_filter)[1:k + 1] / np.sqrt(var)
    assert abs(np.median(ratio) - 1) < 0.15, np.median(ratio)
    assert np.mean(np.abs(ratio - 1) <= 0.15) >= 0.95
