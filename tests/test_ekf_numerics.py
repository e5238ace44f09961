"""NavEKF numerics that only show at the edges: the Joseph form on a precise measurement of a
barely known state (a cold start: 1e5 km of prior sigma, a millimetre-class measurement), and the
vector update's gate.

Reference: the exact posterior P - P h' h P / (h P h' + r), computed in rational arithmetic
(`fractions.Fraction`, independent of floating-point rounding). The short form (I - K H) P gives
1 - K H = 0 in doubles here (K H = 1 - 1e-20), so its posterior variance is 0 or negative and the
update would be refused as not positive definite; the Joseph form keeps it at about r.
"""

from fractions import Fraction

import numpy as np

from flightnav import ekf as E
from flightnav.status import EkfStatus

N = 9
PRIOR_VAR_M2 = 1e16          # 1e5 km 1-sigma on each position axis
R_M2 = 1e-4                  # 1 cm 1-sigma measurement


def _still(x, t_s, dt_s):
    return 0, x.copy(), np.eye(N)


def _filter():
    f = E.NavEKF(N, _still, lambda dt_s: np.zeros((N, N)), gate_probability=0.997)
    P0 = np.diag([PRIOR_VAR_M2] * 3 + [1.0] * (N - 3))
    assert f.initialise(np.zeros(N), P0) == EkfStatus.OK
    return f


def _exact_posterior_var(prior, r):
    p, r = Fraction(prior), Fraction(r)
    return float(p - p * p / (p + r))


def test_joseph_form_keeps_a_precise_update_of_a_barely_known_state():
    f = _filter()
    h = np.zeros(N)
    h[0] = 1.0
    assert f.update(0.5, h, R_M2, hx=0.0, gate=False) == EkfStatus.OK
    exact = _exact_posterior_var(PRIOR_VAR_M2, R_M2)          # = r (1 - 1e-20)
    assert abs(f.P[0, 0] - exact) <= 1e-9 * exact, (f.P[0, 0], exact)
    assert abs(f.x[0] - 0.5) < 1e-12
    assert np.linalg.eigvalsh(f.P).min() > 0.0
    np.testing.assert_array_equal(np.diag(f.P)[1:3], [PRIOR_VAR_M2] * 2)  # untouched axes


def test_joseph_form_in_the_vector_update_too():
    f = _filter()
    H = np.zeros((2, N))
    H[0, 0] = H[1, 1] = 1.0
    assert f.update(np.array([0.5, -0.25]), H, np.diag([R_M2, R_M2]), hx=np.zeros(2),
                    gate=False) == EkfStatus.OK
    exact = _exact_posterior_var(PRIOR_VAR_M2, R_M2)
    for i in (0, 1):
        assert abs(f.P[i, i] - exact) <= 1e-9 * exact, (i, f.P[i, i], exact)
    np.testing.assert_allclose(f.x[:2], [0.5, -0.25], rtol=0, atol=1e-12)


def test_vector_gate_refuses_an_outlier_and_keeps_the_prior_bit_for_bit():
    rng = np.random.default_rng(5)
    f = E.NavEKF(N, _still, lambda dt_s: np.zeros((N, N)), gate_probability=0.997)
    A = rng.normal(size=(N, N))
    assert f.initialise(rng.normal(size=N), A @ A.T + N * np.eye(N)) == EkfStatus.OK
    H = rng.normal(size=(3, N))
    R = np.diag([0.5, 1.0, 2.0])
    S = H @ f.P @ H.T + R
    # 10 sigma along the first axis of S: NIS 100 against a 3-dof 99.7 % gate of 14.2
    z = H @ f.x + 10.0 * np.linalg.cholesky(S)[:, 0]
    x0, P0 = f.x.copy(), f.P.copy()
    assert f.update(z, H, R, hx=H @ f.x, gate=True) == EkfStatus.REJECTED_GATE
    assert f.nis > 14.2
    np.testing.assert_array_equal(f.x, x0)
    np.testing.assert_array_equal(f.P, P0)
    assert f.update(z, H, R, hx=H @ f.x, gate=False) == EkfStatus.OK     # ungated: it moves
    assert not np.array_equal(f.x, x0)
