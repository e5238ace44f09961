"""The two-state clock's process noise reproduces the Allan variance of its power-law noises.

Truth: IEEE Std 1139 (Barnes et al. 1971, "Characterization of frequency stability") relates the
power-law coefficients to the Allan variance, sigma_y^2(tau) = h0 / (2 tau) for white FM and
(2 pi^2 / 3) h_-2 tau for random-walk FM. The test draws a clock from `clock_q` (the exact
discretisation over the sampling step) and measures the overlapping Allan variance of the
simulated phase by its definition, <(x[k+2m] - 2 x[k+m] + x[k])^2> / (2 tau^2). The existing
`tests/test_propagator_process_noise.py` compares values of 1e-24..1e-15 with pytest.approx's
default abs of 1e-12, which passes any of them; here every figure is relative.
"""

import numpy as np
import pytest

from ephemeris.constants import C_MPS
from flightnav.process_noise import ProcessNoise, clock_q

H0 = 2e-22          # white FM (s): 1e-11 / sqrt(tau) frequency stability
H_M2 = 1e-30        # random-walk FM (1/s); the two terms cross near tau = 4e3 s


def _ieee_avar(tau):
    return H0 / (2.0 * tau) + 2.0 * np.pi ** 2 / 3.0 * H_M2 * tau


def _simulate_phase(step_s, n, seed):
    """Phase x (s) of the clock at n epochs step_s apart, driven by clock_q(step_s)."""
    q = clock_q(H0, H_M2, step_s)
    chol = np.linalg.cholesky(q)
    w = np.random.default_rng(seed).standard_normal((n, 2)) @ chol.T
    drift = np.concatenate([[0.0], np.cumsum(w[:-1, 1])])     # d at the start of each step
    x = np.cumsum(drift * step_s + w[:, 0])
    return x


def _overlapping_avar(x, m, step_s):
    tau = m * step_s
    d2 = x[2 * m:] - 2.0 * x[m:-m] + x[:-2 * m]
    return float(np.mean(d2 * d2)) / (2.0 * tau * tau)


@pytest.mark.parametrize("step_s, m", [(10.0, 1), (10.0, 10), (1e4, 1), (1e5, 1), (1e5, 4)])
def test_simulated_allan_variance_matches_ieee_1139(step_s, m):
    """200 000 samples: the estimate's relative 1 sigma is below 1% at m = 1 and a few % at
    m = 4..10 (random-walk FM estimates scatter most), so 8% is > 3 sigma of the estimator and
    far from a halved (-50%) or dropped noise term (the term dominating here is >= 85%)."""
    x = _simulate_phase(step_s, 200_000, seed=int(step_s) + m)
    tau = m * step_s
    got = _overlapping_avar(x, m, step_s)
    assert got == pytest.approx(_ieee_avar(tau), rel=0.08, abs=0.0)


def test_both_noise_terms_are_seen():
    """At tau = 10 s the white FM holds > 99.9% of the Allan variance, at 1e5 s the random walk
    > 95%: a clock_q with either term removed fails one of the two cases above."""
    white, rw = H0 / 20.0, 2 * np.pi ** 2 / 3 * H_M2 * 10.0
    assert rw / (white + rw) < 1e-3
    white, rw = H0 / 2e5, 2 * np.pi ** 2 / 3 * H_M2 * 1e5
    assert white / (white + rw) < 0.05


def test_navigator_block_is_c_squared_times_the_clock_noise():
    """ProcessNoise in metres: c b and c d, so c^2 (exactly representable scale) times clock_q;
    every element is compared relatively (values ~1e-7 m^2 would pass any abs=1e-12 check)."""
    pn = ProcessNoise(1e-14, clock=(H0, H_M2))
    dt = 2000.0
    Q = pn(dt)[6:8, 6:8]
    q1, q2 = H0 / 2.0, 2.0 * np.pi ** 2 * H_M2       # IEEE 1139 <-> two-state densities
    want = C_MPS ** 2 * np.array([[q1 * dt + q2 * dt ** 3 / 3, q2 * dt ** 2 / 2],
                                  [q2 * dt ** 2 / 2, q2 * dt]])
    np.testing.assert_allclose(Q, want, rtol=1e-14, atol=0.0)
