"""Templates from finite ground counts (sim/ground/templates.py).

References: the generating profile's analytic values (`PulseProfile.evaluate(exact=True)`) and
its Fisher information (physics: sigma = 1/sqrt(I)); photon phases drawn with numpy's von Mises
sampler, not the simulator's inverse CDF.
"""

import numpy as np
import pytest

from ephemeris.pulsars import get_pulsar
from flightnav.toa import ToaEstimator
from sim.ground import templates as gt


def _rms_error(profile, tmpl):
    grid = np.arange(4096) / 4096
    return float(np.sqrt(np.mean((tmpl.samples - profile.evaluate(grid, exact=True)) ** 2)))


@pytest.mark.parametrize("name", ["B1937+21", "J0437-4715"])
def test_template_converges_to_the_generating_profile(name):
    """RMS (template - profile) shrinks with counts; at 3e6 counts it is < 2% of the peak."""
    prof = get_pulsar(name).profile
    rng = np.random.default_rng(3)
    errs = [_rms_error(prof, gt.ground_template(prof, n, rng)) for n in (10_000, 300_000, 3_000_000)]
    peak = float(np.max(prof.evaluate(np.arange(4096) / 4096, exact=True)))
    print(name, errs, peak)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.02 * peak


def test_few_count_template_toas_near_fisher_sigma():
    """B1937+21: a template from 20 000 ground counts; 300 flight dwells of 400 source + 400
    background photons at true offset 0. Spread within 0.8-1.4 x the generating profile's
    Fisher sigma. Bias within 3 sigma of sqrt(SE^2 + sigma_template^2): a template from N ground
    counts carries its own phase-reference error, about the Fisher sigma of N counts, common to
    every dwell (a constant TOA offset per template that the flight must budget for)."""
    prof = get_pulsar("B1937+21").profile
    rng = np.random.default_rng(11)
    tmpl = gt.ground_template(prof, 20_000, rng)
    est = ToaEstimator(tmpl.to_pulse_template())
    n_src, n_bkg = 400, 400
    sigma_fisher = 1.0 / np.sqrt(prof.fisher_information(n_src, n_bkg))
    theta = []
    for _ in range(300):
        ph = np.concatenate([gt.draw_profile_phases(prof, n_src, rng), rng.random(n_bkg)])
        r = est.estimate_phases(ph)
        if r.status == 0:
            theta.append((r.theta_cycles + 0.5) % 1.0 - 0.5)
    theta = np.array(theta)
    assert len(theta) >= 290
    print(f"kept {tmpl.n_kept} harmonics; bias {theta.mean():.2e}, sd {theta.std():.2e}, "
          f"Fisher {sigma_fisher:.2e} cycles")
    sigma_template = 1.0 / np.sqrt(prof.fisher_information(20_000, 1.0))
    se = theta.std() / np.sqrt(len(theta))
    print(f"template reference sigma {sigma_template:.2e} cycles, SE {se:.2e}")
    assert abs(theta.mean()) < 3 * np.hypot(se, sigma_template)
    assert 0.8 * sigma_fisher < theta.std() < 1.4 * sigma_fisher


def test_draw_matches_the_profile():
    """The von Mises draw folds to the profile's bin means (chi-square over 32 bins)."""
    from scipy import stats

    prof = get_pulsar("J0437-4715").profile
    ph = gt.draw_profile_phases(prof, 200_000, np.random.default_rng(5))
    counts, _ = np.histogram(ph, bins=32, range=(0, 1))
    expect = prof.sample(32) / 32 * ph.size
    chi2 = float(np.sum((counts - expect) ** 2 / expect))
    assert chi2 < stats.chi2.ppf(0.999, 31)


@pytest.mark.slow
def test_noise_alone_keeps_no_harmonic_at_the_stated_family_false_alarm():
    """Uniform phases (numpy), 1e5 counts (the null distribution does not depend on it), 400 templates: the share that keeps any harmonic is
    consistent with FAMILY_FALSE_ALARM (1e-3; binomial, at most 3 of 400 at p >= 0.99); with a
    per-harmonic threshold of 16 about 8 % would (the old rule, a spurious sharp ripple)."""
    from scipy import stats

    rng = np.random.default_rng(21)
    n_templates = 400
    kept = sum(gt.template_from_phases(rng.random(100_000)).n_kept > 0
               for _ in range(n_templates))
    limit = stats.binom.ppf(0.99, n_templates, gt.FAMILY_FALSE_ALARM)
    print(f"{kept} of {n_templates} noise templates kept a harmonic (limit {limit:.0f})")
    assert kept <= limit
    old_rule = sum(gt.template_from_phases(rng.random(100_000), z_threshold=16.0).n_kept > 0
                   for _ in range(100))
    assert old_rule >= 2                       # 8 % of 100 expected: the old rule does let them in


def test_finite_templates_do_not_overstate_the_fisher_information():
    """J0437-4715 (a smooth profile), 1e6 ground counts, 20 templates: the template's Fisher
    information at the cruise's pulsed share (0.58) is within 25 % of the generating profile's
    (analytic, `evaluate(exact=True)`) for every one; a kept noise harmonic made it 3-5x."""
    prof = get_pulsar("J0437-4715").profile
    x = np.arange(4096) / 4096

    def info(t, a=0.58):
        t = t / np.mean(t)
        return float(np.mean((a * np.gradient(t, x)) ** 2 / ((1 - a) + a * t)))

    ref = info(np.asarray(prof.evaluate(x, exact=True)))
    rng = np.random.default_rng(5)
    ratios = [info(gt.ground_template(prof, 1_000_000, rng).samples) / ref for _ in range(20)]
    print(f"Fisher ratio template / profile: {min(ratios):.3f} .. {max(ratios):.3f}")
    assert max(ratios) < 1.25
