"""Filter consistency statistics: NEES, NIS, their chi-square bounds, innovation whiteness.

Bar-Shalom, Li and Kirubarajan (2001), section 5.4 (docs/physics.md section 8). For a consistent
filter the normalised estimation error squared e = x~' P^-1 x~ (x~ = truth - estimate) is
chi-square with n degrees of freedom, and the normalised innovation squared of a scalar
measurement is chi-square with 1. Averaged over N independent runs (or, for the innovations of
one run, over K epochs) N * mean is chi-square with N n degrees of freedom, which gives the
two-sided acceptance interval `chi2_interval`.
"""

from __future__ import annotations

import numpy as np
from scipy.special import gammaincinv, ndtri

# The quantiles below are scipy.stats' own formulas (chi2: 2 gammaincinv(k / 2, q); norm:
# ndtri(q); loc 0, scale 1) through scipy.special: importing scipy.stats costs the run ~0.8 s.
# tests/test_consistency_bounds.py holds them to scipy.stats bit for bit.


def chi2_ppf(q, dof):
    """scipy.chi2_ppf(q, dof) for 0 < q < 1, dof >= 1 (the same doubles)."""
    return 2 * gammaincinv(dof / 2, q)


def norm_ppf(q):
    """scipy.norm_ppf(q) for 0 < q < 1 (the same doubles)."""
    return ndtri(q)


def nees(error, cov) -> np.ndarray:
    """Normalised estimation error squared e = x~' P^-1 x~, by Cholesky solve (no inverse).

    Parameters
    ----------
    error : array (..., n)
        Truth minus estimate.
    cov : array (..., n, n)
        The filter's covariance for the same epochs.

    Returns
    -------
    ndarray (...)
        NaN where `cov` is not positive definite.
    """
    error = np.asarray(error, dtype=np.float64)
    cov = np.asarray(cov, dtype=np.float64)
    flat_e = error.reshape(-1, error.shape[-1])
    flat_p = cov.reshape(-1, cov.shape[-1], cov.shape[-1])
    out = np.full(flat_e.shape[0], np.nan)
    # scale to unit diagonal first: position (m^2) and clock (s^2) differ by ~30 orders
    diag = np.diagonal(flat_p, axis1=1, axis2=2)
    ok = np.flatnonzero(np.all(diag > 0, axis=1))
    d = np.sqrt(diag[ok])
    pn = flat_p[ok] / (d[:, :, None] * d[:, None, :])
    en = flat_e[ok] / d
    # all epochs at once: LAPACK runs per matrix as in a loop, so the same doubles; a matrix
    # that is not positive definite fails the whole stack, then it goes epoch by epoch
    try:
        low = np.linalg.cholesky(pn)
    except np.linalg.LinAlgError:
        low = None
    if low is not None:
        w = np.linalg.solve(low, en[:, :, None])[:, :, 0]
        for j, i in enumerate(ok.tolist()):
            out[i] = float(w[j] @ w[j])
    else:
        for j, i in enumerate(ok.tolist()):
            try:
                low_j = np.linalg.cholesky(pn[j])
            except np.linalg.LinAlgError:
                continue
            w_j = np.linalg.solve(low_j, en[j])
            out[i] = float(w_j @ w_j)
    return out.reshape(error.shape[:-1])


def nis(innovation, innovation_var) -> np.ndarray:
    """Normalised innovation squared of scalar measurements: y^2 / S."""
    y = np.asarray(innovation, dtype=np.float64)
    s = np.asarray(innovation_var, dtype=np.float64)
    return y * y / s


def chi2_interval(dof: int, n_samples: int, confidence: float = 0.95) -> tuple[float, float]:
    """Acceptance interval for the MEAN of `n_samples` chi-square(`dof`) values.

    n_samples * mean ~ chi-square(n_samples * dof), so the interval is
    [chi2_{N n}((1-c)/2) / N, chi2_{N n}((1+c)/2) / N]. docs/physics.md: n = 6, N = 50 gives
    [5.08, 7.00]; NIS (n = 1), N = 50 gives [0.65, 1.43].
    """
    if dof < 1 or n_samples < 1:
        raise ValueError(f"chi2_interval: dof and n_samples must be >= 1, got {dof}, {n_samples}")
    alpha = 1.0 - confidence
    k = dof * n_samples
    lo = chi2_ppf(alpha / 2.0, k) / n_samples
    hi = chi2_ppf(1.0 - alpha / 2.0, k) / n_samples
    return float(lo), float(hi)


def ensemble_fraction_inside(values, dof: int, confidence: float = 0.95):
    """For an (N runs, K epochs) array of NEES or NIS, the ensemble mean per epoch and the
    fraction of epochs whose mean lies inside the chi-square interval for N runs.

    NaN entries (a run with no value at that epoch) are left out of that epoch's mean, and the
    interval is taken for the number of runs actually present.

    Returns
    -------
    mean : ndarray (K,)
    inside : ndarray of bool (K,)
    fraction : float
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2:
        raise ValueError("ensemble_fraction_inside: values must be (runs, epochs)")
    finite = np.isfinite(v)
    count = np.sum(finite, axis=0)
    # mean of the runs present at each epoch; NaN where none is (no warning for those)
    total = np.sum(np.where(finite, v, 0.0), axis=0)
    mean = np.full(v.shape[1], np.nan)
    np.divide(total, count, out=mean, where=count > 0)
    inside = np.zeros(v.shape[1], dtype=bool)
    for k in range(v.shape[1]):
        if count[k] == 0:
            continue
        lo, hi = chi2_interval(dof, int(count[k]), confidence)
        inside[k] = lo <= mean[k] <= hi
    valid = count > 0
    frac = float(np.mean(inside[valid])) if np.any(valid) else float("nan")
    return mean, inside, frac


def time_average_test(values, dof: int, confidence: float = 0.95):
    """Single-run test: the time average of K chi-square(dof) values against the interval for K.

    Returns (mean, (lo, hi), inside). Valid as a strict test only for values independent in time
    (innovations of a consistent filter); state errors are correlated, so for NEES it is a
    plausibility check.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), (float("nan"), float("nan")), False
    lo, hi = chi2_interval(dof, v.size, confidence)
    m = float(np.mean(v))
    return m, (lo, hi), bool(lo <= m <= hi)


def autocorrelation(x, max_lag: int) -> np.ndarray:
    """Normalised sample autocorrelation rho(1..max_lag) of a sequence (mean removed)."""
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    x = x - x.mean()
    denom = float(x @ x)
    k = x.size
    max_lag = min(max_lag, k - 1)
    if denom == 0.0 or max_lag < 1:
        return np.zeros(0)
    return np.array([float(x[:-lag] @ x[lag:]) / denom for lag in range(1, max_lag + 1)])


def whiteness(normalised_innovations, max_lag: int = 10, confidence: float = 0.95):
    """Innovation whiteness: the share of autocorrelation lags inside +-z/sqrt(K).

    Parameters
    ----------
    normalised_innovations : array (K,)
        y / sqrt(S) of successive accepted measurements.

    Returns
    -------
    rho : ndarray (max_lag,)
    bound : float
        z_{(1+c)/2} / sqrt(K) (1.96/sqrt(K) at 95%).
    fraction_inside : float
    """
    x = np.asarray(normalised_innovations, dtype=np.float64)
    x = x[np.isfinite(x)]
    rho = autocorrelation(x, max_lag)
    bound = float(norm_ppf(0.5 + confidence / 2.0) / np.sqrt(max(x.size, 1)))
    frac = float(np.mean(np.abs(rho) <= bound)) if rho.size else float("nan")
    return rho, bound, frac
