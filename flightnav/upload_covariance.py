"""The timing-model error an upload states for itself: its fit covariance and red-noise allowance.

A ground fit (sim.ground.timing_fit) gives the parameter covariance C of (phase offset [cycles],
dF0 [Hz], dF1 [Hz/s]) at the fit epoch. The model's phase error at age a then has variance
g(a)^T C g(a), g = (1, a, a^2/2), in cycles^2; divided by the model's F0^2 it is a time variance.
When the ground's fit showed red timing noise (its reduced chi-square above 1), the upload also
carries the noise density `red_noise_q` (s^2/s^3, random-walk frequency modulation)
and the prediction grows by q a^3 / 3 (s^2) on top:

    sigma_s(a)^2 = g(a)^T C g(a) / F0^2 + q a^3 / 3

The covariance is flight data: `checked_covariance` refuses, by name, a matrix that is not 3x3,
not finite, not symmetric or not positive semi-definite, and a q that is negative or not finite.
"""

from __future__ import annotations

import numpy as np

from ephemeris.errors import InputError

N_PARAMS = 3                 # phase offset, dF0, dF1
SYMMETRY_RTOL = 1e-9         # |C - C^T| relative to sqrt(|C_ii C_jj|)
PSD_RTOL = 1e-12             # eigenvalues of the correlation matrix above -PSD_RTOL


class CovarianceError(InputError):
    """An uploaded covariance the flight software cannot use (the message says why)."""


def checked_covariance(cov, red_noise_q=0.0, where: str = "upload") -> tuple[np.ndarray, float]:
    """(C as a float64 (3, 3) array, q as float), or `CovarianceError` naming the defect."""
    if isinstance(cov, (list, tuple)) and (len(cov) != N_PARAMS or any(   # before any copy
            isinstance(r, (list, tuple)) and len(r) != N_PARAMS for r in cov)):
        raise CovarianceError(f"{where}: covariance must be {N_PARAMS}x{N_PARAMS} "
                              f"(phase, dF0, dF1), got {len(cov)} rows of "
                              f"{[len(r) if isinstance(r, (list, tuple)) else 1 for r in cov][:4]}")
    try:
        c = np.array(cov, dtype=np.float64)
    except (TypeError, ValueError):
        raise CovarianceError(f"{where}: covariance is not a numeric matrix") from None
    if c.shape != (N_PARAMS, N_PARAMS):
        raise CovarianceError(f"{where}: covariance must be {N_PARAMS}x{N_PARAMS} "
                              f"(phase, dF0, dF1), got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise CovarianceError(f"{where}: covariance has a non-finite element")
    d = np.diag(c)
    if np.any(d < 0):
        raise CovarianceError(f"{where}: covariance has a negative variance on its diagonal")
    scale = np.sqrt(np.outer(d, d))
    if np.any(np.abs(c - c.T) > SYMMETRY_RTOL * np.maximum(scale, np.finfo(float).tiny)):
        raise CovarianceError(f"{where}: covariance is not symmetric")
    inv = np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 0.0)
    corr = c * np.outer(inv, inv)            # unit diagonal: the PSD test is scale-free
    if np.min(np.linalg.eigvalsh(0.5 * (corr + corr.T))) < -PSD_RTOL:
        raise CovarianceError(f"{where}: covariance is not positive semi-definite")
    try:
        q = float(red_noise_q)
    except (TypeError, ValueError):
        raise CovarianceError(f"{where}: red_noise_q is not a number") from None
    if not (np.isfinite(q) and q >= 0):
        raise CovarianceError(f"{where}: red_noise_q must be finite and >= 0, got {q!r}")
    return c, q                              # unchanged: the filter uses the bits sent


def phase_variance_cycles2(cov: np.ndarray, age_s: float) -> float:
    """g(a)^T C g(a): the model's phase-error variance at age a (cycles^2)."""
    g = np.array([1.0, age_s, 0.5 * age_s * age_s])
    return float(g @ cov @ g)


def model_error_sigma_s(cov: np.ndarray, red_noise_q: float, f0_hz: float, age_s: float) -> float:
    """1-sigma timing-model error (s) at age a: sqrt(g^T C g / F0^2 + q a^3 / 3)."""
    a = max(float(age_s), 0.0)
    var = phase_variance_cycles2(cov, a) / (f0_hz * f0_hz) + red_noise_q * a ** 3 / 3.0
    return float(np.sqrt(max(var, 0.0)))
