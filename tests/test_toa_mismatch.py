"""Template-mismatch test of the TOA estimator (flightnav.toa_mismatch).

References: scipy.stats (chi-square quantiles and distribution, binomial bounds) for the
statistic's calibration; dwells drawn exactly from the generating profiles (von Mises mixtures,
numpy's sampler) for the false-alarm rate; real Fermi-LAT photons of J0030+0451 (tests/data/real)
for the acceptance case.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from ephemeris.pulsars import get_pulsar
from flightnav.status import ToaStatus
from flightnav.toa import PulseTemplate, ToaEstimator
from flightnav.toa_mismatch import FITTED_PARAMETERS, MIN_EXPECTED
from sim.ground.templates import draw_profile_phases

# (pulsar, mean source counts, mean background counts) of a dwell: the default cruise's
# three pulsars at the sizes of their 5e4 s dwells (J0437-4715 bright, B1821-24 faint)
DWELLS = (("B1937+21", 3000, 20000), ("J0437-4715", 5000, 5000), ("B1821-24", 1500, 20000))


def _dwell(rng, profile, n_src, n_bkg):
    return np.concatenate([draw_profile_phases(profile, rng.poisson(n_src), rng),
                           rng.random(rng.poisson(n_bkg))])


def test_thresholds_are_the_scipy_chi_square_quantiles():
    """Thresholds for B bins: scipy.stats.chi2.ppf(1 - p, B - 3) (B - 1 - two fitted)."""
    est = ToaEstimator(PulseTemplate.from_profile(get_pulsar("B1937+21").profile),
                       max_events=16, mismatch_false_alarm=1e-3)
    assert sorted(est.mismatch.thresholds) == [8, 16, 32, 64]
    for b, thr in est.mismatch.thresholds.items():
        ref = stats.chi2.ppf(1 - 1e-3, b - 1 - FITTED_PARAMETERS)
        assert abs(thr - ref) < 1e-9 * ref, b


@pytest.mark.slow   # 450 dwells of up to 25 000 events: about 20 s
def test_refusal_rate_on_dwells_drawn_from_the_template_is_the_stated_false_alarm():
    """450 seeded dwells drawn from the template's own profile (150 per pulsar): refusals at a
    stated false-alarm probability of 0.05 inside the two-sided 99.9 % binomial interval, the
    statistic's distribution not distinguishable from chi-square(61) (KS p > 1e-3), and at the
    flight default 1e-3 no more refusals than the binomial 99.9 % upper bound."""
    n_each, p = 150, 0.05
    refused, refused_default, chi2 = 0, 0, []
    for j, (name, n_src, n_bkg) in enumerate(DWELLS):
        profile = get_pulsar(name).profile
        tpl = PulseTemplate.from_profile(profile)
        est = ToaEstimator(tpl, max_events=100_000, mismatch_false_alarm=p)
        default = ToaEstimator(tpl, max_events=16).mismatch.thresholds
        rng = np.random.default_rng(1000 + j)
        for _ in range(n_each):
            res = est.estimate_phases(_dwell(rng, profile, n_src, n_bkg))
            assert res.status in (ToaStatus.OK, ToaStatus.TEMPLATE_MISMATCH), res.reason
            assert res.mismatch_bins == 64
            chi2.append(res.mismatch_chi2)
            refused += res.status == ToaStatus.TEMPLATE_MISMATCH
            refused_default += res.mismatch_chi2 > default[64]
    n = n_each * len(DWELLS)
    lo, hi = stats.binom.ppf([0.0005, 0.9995], n, p)
    print(f"refused {refused} of {n} at p = {p} (99.9 % interval {lo:.0f}..{hi:.0f}); "
          f"{refused_default} at p = 1e-3; mean chi-square {np.mean(chi2):.2f} for 61 dof")
    assert lo <= refused <= hi
    assert refused_default <= stats.binom.ppf(0.999, n, 1e-3)
    assert stats.kstest(chi2, stats.chi2(64 - 1 - FITTED_PARAMETERS).cdf).pvalue > 1e-3


def test_smeared_dwell_is_refused_by_the_mismatch_test_alone():
    """A dwell whose phase drifts by 0.15 cycles across it (a timing model off in frequency)
    is refused TEMPLATE_MISMATCH with a reason; with the test off the same dwell is `ok`."""
    profile = get_pulsar("B1937+21").profile
    tpl = PulseTemplate.from_profile(profile)
    rng = np.random.default_rng(7)
    ph = _dwell(rng, profile, 3000, 20000)
    ph = ph + 0.15 * rng.random(ph.size)          # event times uniform over the dwell
    res = ToaEstimator(tpl, max_events=100_000).estimate_phases(ph)
    assert res.status == ToaStatus.TEMPLATE_MISMATCH
    assert res.reason.startswith("template mismatch: chi-square") and "64 bins" in res.reason
    assert res.as_dict()["status_name"] == "template_mismatch"
    off = ToaEstimator(tpl, max_events=100_000, mismatch_bins=0).estimate_phases(ph)
    assert off.status == ToaStatus.OK and np.isnan(off.mismatch_chi2)


def test_histogram_path_runs_the_same_test():
    """The binned path (estimate_histogram, 16384 fine bins) gives the same statistic to the
    fine binning's resolution as the events themselves."""
    profile = get_pulsar("J0437-4715").profile
    tpl = PulseTemplate.from_profile(profile)
    est = ToaEstimator(tpl, max_events=100_000)
    ph = _dwell(np.random.default_rng(3), profile, 5000, 5000)
    a = est.estimate_phases(ph)
    counts = np.bincount((ph * est.n_fine_bins).astype(int), minlength=est.n_fine_bins)
    b = est.estimate_histogram(counts)
    assert a.mismatch_bins == b.mismatch_bins == 64
    assert abs(a.mismatch_chi2 - b.mismatch_chi2) < 0.05 * a.mismatch_chi2


@pytest.mark.parametrize("n_total", [300, 900, 3000])
def test_bins_merge_until_every_expected_count_is_five(n_total):
    """B is the largest of 64, 32, 16, 8 whose smallest expected count (bin means of the fitted
    model by a 64x finer midpoint rule, independent of the estimator's integral table) is >= 5;
    a dwell too small for 8 bins is not tested."""
    profile = get_pulsar("J0437-4715").profile
    tpl = PulseTemplate.from_profile(profile)
    est = ToaEstimator(tpl, max_events=100_000)
    ph = _dwell(np.random.default_rng(n_total), profile, n_total / 2, n_total / 2)
    res = est.estimate_phases(ph)
    assert res.status in (ToaStatus.OK, ToaStatus.TEMPLATE_MISMATCH), res.reason
    n, a, th = ph.size, res.pulsed_fraction, res.theta_cycles
    want = 0
    for b in (64, 32, 16, 8):
        fine = (np.arange(64 * b) + 0.5) / (64 * b)
        f_bin = tpl.evaluate(fine - th).reshape(b, 64).mean(axis=1)
        if np.min(n / b * ((1 - a) + a * f_bin)) >= MIN_EXPECTED:
            want = b
            break
    assert res.mismatch_bins == want
    if want == 0:
        assert np.isnan(res.mismatch_chi2)
    else:
        o = np.bincount((ph % 1.0 * want).astype(int), minlength=want)
        fine = (np.arange(64 * want) + 0.5) / (64 * want)
        e = n / want * ((1 - a) + a * tpl.evaluate(fine - th).reshape(want, 64).mean(axis=1))
        assert abs(res.mismatch_chi2 - np.sum((o - e) ** 2 / e)) < 1e-3 * res.mismatch_chi2


def test_bad_settings_are_refused_at_construction():
    tpl = PulseTemplate.from_profile(get_pulsar("B1937+21").profile)
    for bins in (4, 48, 32768):
        with pytest.raises(ValueError, match="template-mismatch bins"):
            ToaEstimator(tpl, max_events=16, mismatch_bins=bins)
    with pytest.raises(ValueError, match="false-alarm"):
        ToaEstimator(tpl, max_events=16, mismatch_false_alarm=0.0)


# -- real photons ---------------------------------------------------------------------------------
REAL = Path(__file__).parent / "data" / "real"
J0030_EVENTS = REAL / "J0030+0451_P8_15.0deg_239557517_458611204_ft1weights_GEO_wt.gt.0.4.fits"


@pytest.fixture(scope="module")
def j0030():
    """Fermi-LAT J0030+0451 photons (6973, weights > 0.4; 2008-2015) folded with the shipped
    J0030+0451_post.par by the ground pipeline (phases equal PINT's to 10 ns:
    tests/test_formats_realdata_pint.py), the file's three-Gaussian template, the photons' SSB
    times (s from the first) and their time from PEPOCH (s)."""
    from ephemeris.parfile import ParFile
    from sim.formats.ogip_events import read_events
    from sim.formats.templates import read_gauss_template
    from sim.ground.toa_pipeline import photon_phases

    events = read_events(J0030_EVENTS, weight_column="PSRJ0030+0451", apply_gti=False)
    par = REAL / "J0030+0451_post.par"
    ph = photon_phases(events, par)
    t = ph.ssb_tdb
    i0 = int(np.argmin(t.sec))
    x = (t.sec - t.sec[i0]).astype(np.float64) + (t.frac - t.frac[i0])
    n, f = t.diff_parts(ParFile.read(par).get_mjd("PEPOCH"))
    tpl = read_gauss_template(REAL / "templateJ0030.3gauss").pulse_template()
    return ph.phase_frac, tpl, x, n.astype(np.float64) + f


def _phase_connected(phases, tpl, x):
    """The shipped ephemeris drifts by 0.1 cycle over the 7 years: 12 TOAs (one per twelfth of
    the photons) with a quadratic through them (numpy weighted least squares) give the F0, F1
    corrections; the phases with them removed are the fold of the corrected ephemeris."""
    est = ToaEstimator(tpl, max_events=10_000, mismatch_bins=0)
    order = np.argsort(x)
    t_k, th_k, sig_k = [], [], []
    for idx in np.array_split(order, 12):
        res = est.estimate_phases(phases[idx])
        assert res.ok, res.reason
        t_k.append(np.mean(x[idx]))
        th_k.append(res.theta_cycles)
        sig_k.append(res.sigma_theta_cycles)
    span = float(np.max(x))
    c = np.polyfit(np.array(t_k) / span, th_k, 2, w=1.0 / np.array(sig_k))
    assert abs(c[1] + c[0]) > 0.05            # the shipped model's drift: > 0.05 cycle
    return phases - (c[0] * (x / span) ** 2 + c[1] * (x / span)), order


@pytest.mark.slow   # the ground pipeline folds the 6973 photons in about 10 s
def test_real_photons_with_a_drifting_ephemeris_are_refused(j0030):
    """The issue's case: real J0030+0451 photons folded with an ephemeris whose F1 is wrong by
    1e-17 Hz/s (10x the par's own F1 uncertainty; 0.1 cycle of drift per ~10 months) give an
    `ok` TOA without the mismatch test and are refused TEMPLATE_MISMATCH with it, in every
    one of 8 consecutive stretches of ~870 photons; the same photons with the phase-connected
    ephemeris pass in all 8 (false-alarm probability 1e-3 each). The shipped ephemeris, 0.1 cycle
    of drift over the whole span, is refused on all 6973 photons at once. (So are the
    phase-connected ones, chi-square 259 for 61 dof: at 7000 photons the three-Gaussian template
    is not their profile; the stretches' chi-square, 28-56 for 29 dof, show it too, below the
    threshold.)"""
    phases, tpl, x, dt_pepoch = j0030
    est = ToaEstimator(tpl, max_events=10_000)
    whole = est.estimate_phases(phases)
    assert whole.status == ToaStatus.TEMPLATE_MISMATCH, whole.reason
    print(f"shipped ephemeris, all photons: {whole.reason}")
    good, order = _phase_connected(phases, tpl, x)
    drifting = good + 0.5 * 1e-17 * dt_pepoch ** 2
    off = ToaEstimator(tpl, max_events=10_000, mismatch_bins=0)
    for k, idx in enumerate(np.array_split(order, 8)):
        ok = est.estimate_phases(good[idx])
        bad = est.estimate_phases(drifting[idx])
        print(f"stretch {k}: {idx.size} photons, correct chi-square {ok.mismatch_chi2:.1f} "
              f"({ok.mismatch_bins} bins, threshold {ok.mismatch_threshold:.1f}), drifting "
              f"{bad.mismatch_chi2:.1f}")
        assert ok.status == ToaStatus.OK, ok.reason
        assert bad.status == ToaStatus.TEMPLATE_MISMATCH, bad.reason
        assert off.estimate_phases(drifting[idx]).status == ToaStatus.OK
