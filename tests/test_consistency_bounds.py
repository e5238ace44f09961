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
