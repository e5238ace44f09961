"""NEES/NIS statistics against the worked examples of docs/physics.md section 8 and known
distributions."""

import numpy as np
import pytest

from sim.analysis import consistency as analysis


def test_chi2_interval_examples():
    assert analysis.chi2_interval(6, 50) == pytest.approx((5.08, 7.00), abs=0.005)
    assert analysis.chi2_interval(6, 100) == pytest.approx((5.34, 6.70), abs=0.005)
    assert analysis.chi2_interval(1, 50) == pytest.approx((0.65, 1.43), abs=0.005)


def test_nees_matches_explicit_formula_and_survives_bad_scaling():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(8, 8))
    p = a @ a.T + 8 * np.eye(8)
    scale = np.array([1e4, 1e4, 1e4, 1e-2, 1e-2, 1e-2, 1e-7, 1e-12])  # m, m/s, s, s/s
    p = p * np.outer(scale, scale)
    e = rng.normal(size=8) * scale
    assert analysis.nees(e, p) == pytest.approx(e @ np.linalg.solve(p, e), rel=1e-9)
    assert np.isnan(analysis.nees(e, -p))


def test_consistent_gaussian_ensemble_passes_and_biased_fails():
    rng = np.random.default_rng(11)
    n, runs, epochs = 6, 40, 200
    cov = np.diag([4.0, 1.0, 9.0, 0.25, 1.0, 2.0])
    low = np.linalg.cholesky(cov)
    err = rng.normal(size=(runs, epochs, n)) @ low.T
    e = analysis.nees(err, np.broadcast_to(cov, (runs, epochs, n, n)))
    _, _, frac = analysis.ensemble_fraction_inside(e, n)
    assert frac >= 0.9
    # covariance reported too small by 1.5x in variance: the test must see it
    _, _, frac_bad = analysis.ensemble_fraction_inside(e * 1.5, n)
    assert frac_bad < 0.2


def test_time_average_and_whiteness():
    rng = np.random.default_rng(5)
    y = rng.normal(size=400)
    m, (lo, hi), ok = analysis.time_average_test(analysis.nis(y, np.ones_like(y)), 1)
    assert ok and lo < 1 < hi
    _, bound, frac = analysis.whiteness(y, max_lag=10)
    assert bound == pytest.approx(1.96 / 20, rel=1e-3)
    assert frac >= 0.8
    # a strongly correlated sequence (AR(1), phi = 0.8) is not white
    ar = np.zeros(400)
    for k in range(1, 400):
        ar[k] = 0.8 * ar[k - 1] + y[k]
    _, _, frac_ar = analysis.whiteness(ar, max_lag=10)
    assert frac_ar < 0.3


def test_nees_batched_is_the_per_epoch_solve_bit_for_bit():
    """`nees` on a stack gives the very doubles of one Cholesky solve per epoch, also when some
    epochs' covariances are not positive definite (NaN there)."""
    from sim.analysis.consistency import nees as batched

    def per_epoch(e, p):
        diag = np.diag(p)
        if not np.all(diag > 0):
            return np.nan
        d = np.sqrt(diag)
        try:
            low = np.linalg.cholesky(p / np.outer(d, d))
        except np.linalg.LinAlgError:
            return np.nan
        w = np.linalg.solve(low, e / d)
        return float(w @ w)

    rng = np.random.default_rng(0)
    n = 400
    a = rng.standard_normal((n, 9, 9))
    s = 10.0 ** rng.uniform(-15, 8, (n, 9))
    p = (a @ a.transpose(0, 2, 1) + 0.1 * np.eye(9)) * s[:, :, None] * s[:, None, :]
    e = rng.standard_normal((n, 9)) * s
    ref = np.array([per_epoch(e[i], p[i]) for i in range(n)])
    assert batched(e, p).tobytes() == ref.tobytes()
    p[5, 2, 2] = -1.0
    p[9, 0, 1] = p[9, 1, 0] = 1e30
    ref = np.array([per_epoch(e[i], p[i]) for i in range(n)])
    got = batched(e, p)
    assert np.isnan(got[[5, 9]]).all() and got.tobytes() == ref.tobytes()


def test_quantiles_are_scipy_stats_bit_for_bit():
    """The chi-square and normal quantiles through scipy.special are scipy.stats' doubles."""
    from scipy import stats

    for dof in (1, 2, 6, 9, 50, 300, 9 * 9676, 1_000_000):
        for q in (1e-9, 0.001, 0.025, 0.05, 0.5, 0.9973, 0.975, 1.0 - 1e-9):
            assert analysis.chi2_ppf(q, dof) == stats.chi2.ppf(q, dof)
    for q in (1e-9, 0.025, 0.5, 0.975, 0.99865):
        assert analysis.norm_ppf(q) == stats.norm.ppf(q)
    from sim.ground import timing_fit

    for dof in (1, 3, 7, 40, 500):
        expected = (float(dof) if timing_fit.RED_NOISE_RULE == "excess"
                    else stats.chi2.ppf(0.99, dof))
        assert timing_fit.red_noise_threshold(dof) == expected
        assert float(2 * timing_fit.gammaincinv(dof / 2, 0.99)) == stats.chi2.ppf(0.99, dof)
