"""The standard errors a template built from photons states for its Fourier coefficients
(`sim.formats.templates.profile_from_phases`, `sigma_coeffs`) against the scatter of the same
coefficients over independent photon sets.

Independent reference: the empirical standard deviation of alpha_k and beta_k over 400 photon
sets drawn from a von Mises pulse on a uniform background (scipy.stats.vonmises as the sampler);
with 400 sets that standard deviation is known to ~3.5 %, so 10 % is a 3-sigma margin, and an
error stated twice too large (or too small) fails.
"""

import numpy as np
import pytest
from scipy.stats import vonmises

from sim.formats.templates import profile_from_phases

N_SETS, N_PHOTONS, HARMONICS = 400, 500, 4


def _photon_set(rng):
    pulsed = rng.random(N_PHOTONS) < 0.4
    phase = rng.random(N_PHOTONS)
    phase[pulsed] = (vonmises.rvs(3.0, size=int(pulsed.sum()), random_state=rng)
                     / (2 * np.pi) + 0.3) % 1.0
    return phase


@pytest.mark.parametrize("weighted", [False, True])
def test_stated_coefficient_errors_match_their_scatter(weighted):
    rng = np.random.default_rng(20261222)
    # weights independent of phase (the same vector in every set), so the scatter formula holds
    w = rng.uniform(0.2, 1.0, N_PHOTONS) if weighted else None
    coeffs, stated = [], []
    for _ in range(N_SETS):
        t = profile_from_phases(_photon_set(rng), weights=w, n_harmonics=HARMONICS, select=False)
        coeffs.append(t.coeffs)
        stated.append(t.sigma_coeffs)
    coeffs, stated = np.array(coeffs), np.array(stated)
    # alpha_k = Re c_k, beta_k = -Im c_k; sigma_coeffs = sigma_alpha - i sigma_beta (both tapered)
    ratio_alpha = np.std(coeffs.real, axis=0, ddof=1) / np.mean(stated.real, axis=0)
    ratio_beta = np.std(coeffs.imag, axis=0, ddof=1) / np.mean(-stated.imag, axis=0)
    np.testing.assert_allclose(ratio_alpha, 1.0, atol=0.10)
    np.testing.assert_allclose(ratio_beta, 1.0, atol=0.10)
