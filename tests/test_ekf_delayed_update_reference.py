"""NavEKF.update with a delayed measurement, scalar and vector, against "update at the
measurement epoch and re-propagate" written here in numpy, and its refusals of a non-positive S.

Reference (flightnav/ekf.py, module notes): a measurement of the state at an earlier epoch m,
with P_m the covariance there and Phi the STM from m to now, is applied so that the result
equals the textbook Kalman update at m (K_m = P_m H' S^-1, S = H P_m H' + R, Joseph-form
P_m+ = (I - K_m H) P_m (I - K_m H)' + K_m R K_m') carried to now by the linear propagation
x_k+ = x_k + Phi (x_m+ - x_m), P_k+ = P_k + Phi (P_m+ - P_m) Phi' - where the current P_k is
Phi P_m Phi' + Q for some process noise Q, which the update leaves as it was. numpy's inverse
and products form the reference; tolerance 1e-10 relative (a handful of 6x6 products).
"""

from __future__ import annotations

import numpy as np
import pytest

from flightnav.ekf import NavEKF
from flightnav.status import EkfStatus

N = 6


def _spd(rng, scale):
    a = rng.standard_normal((N, N))
    return scale * (a @ a.T + N * np.eye(N))


def _setup(seed):
    rng = np.random.default_rng(seed)
    phi = np.eye(N) + 0.3 * rng.standard_normal((N, N))
    p_m = _spd(rng, 1.0)
    q = _spd(rng, 0.05)
    p_k = phi @ p_m @ phi.T + q
    x_k = rng.standard_normal(N)
    ekf = NavEKF(N, lambda x, t, dt: (0, x, np.eye(N)), lambda dt: np.zeros((N, N)))
    assert ekf.initialise(x_k, p_k) == EkfStatus.OK
    return rng, ekf, phi, p_m, p_k, x_k


def _reference(x_k, p_k, p_m, phi, z, H, R, hx):
    H = np.atleast_2d(H)
    R = np.atleast_2d(R)
    S = H @ p_m @ H.T + R
    K = p_m @ H.T @ np.linalg.inv(S)
    y = np.atleast_1d(z - hx)
    ikh = np.eye(N) - K @ H
    pm_post = ikh @ p_m @ ikh.T + K @ R @ K.T
    return x_k + phi @ (K @ y), p_k + phi @ (pm_post - p_m) @ phi.T, float(y @ np.linalg.solve(S, y))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_delayed_scalar_update_is_the_update_at_m_carried_to_now(seed):
    rng, ekf, phi, p_m, p_k, x_k = _setup(seed)
    h = rng.standard_normal(N)
    z, r, hx = 0.7, 0.4, 0.1
    st = ekf.update(z, h, r, hx=hx, gate=False, P_ref=p_m.copy(), Phi=phi.copy())
    assert st == EkfStatus.OK
    x_want, p_want, nis = _reference(x_k, p_k, p_m, phi, z, h, r, hx)
    assert np.allclose(ekf.x, x_want, rtol=1e-10, atol=1e-12)
    assert np.allclose(ekf.P, 0.5 * (p_want + p_want.T), rtol=1e-10, atol=1e-12)
    assert ekf.nis == pytest.approx(nis, rel=1e-10)
    assert np.allclose(ekf.K.reshape(-1), (phi @ p_m @ h) / (h @ p_m @ h + r), rtol=1e-10)


@pytest.mark.parametrize("seed", [4, 5])
def test_a_delayed_vector_update_is_the_update_at_m_carried_to_now(seed):
    rng, ekf, phi, p_m, p_k, x_k = _setup(seed)
    H = rng.standard_normal((2, N))
    R = np.array([[0.5, 0.1], [0.1, 0.3]])
    z, hx = np.array([0.3, -0.8]), np.array([0.05, 0.02])
    st = ekf.update(z, H, R, hx=hx, gate=False, P_ref=p_m.copy(), Phi=phi.copy())
    assert st == EkfStatus.OK
    x_want, p_want, nis = _reference(x_k, p_k, p_m, phi, z, H, R, hx)
    assert np.allclose(ekf.x, x_want, rtol=1e-10, atol=1e-12)
    assert np.allclose(ekf.P, 0.5 * (p_want + p_want.T), rtol=1e-10, atol=1e-12)
    assert ekf.nis == pytest.approx(nis, rel=1e-10)
    # and undelayed (P_ref = P now, Phi = I) it is the textbook update at now
    rng, ekf, phi, p_m, p_k, x_k = _setup(seed)
    assert ekf.update(z, H, R, hx=hx, gate=False) == EkfStatus.OK
    x_want, p_want, _ = _reference(x_k, p_k, p_k, np.eye(N), z, H, R, hx)
    assert np.allclose(ekf.x, x_want, rtol=1e-10, atol=1e-12)
    assert np.allclose(ekf.P, 0.5 * (p_want + p_want.T), rtol=1e-10, atol=1e-12)


def test_a_non_positive_innovation_variance_is_refused_and_the_prior_kept():
    rng, ekf, phi, p_m, p_k, x_k = _setup(7)
    h = rng.standard_normal(N)
    s_h = float(h @ p_k @ h)
    p_k = ekf.P.copy()                      # as initialise stored it (symmetrised)
    # scalar: S = h P_m h' + r not positive: r = 0 along a row of no variance (h = 0), and
    # r = 0 with a (broken) delayed covariance negative along h
    assert ekf.update(1.0, np.zeros(N), 0.0, gate=False) == EkfStatus.S_NOT_PD
    assert np.array_equal(ekf.x, x_k) and np.array_equal(ekf.P, p_k)
    st = ekf.update(1.0, h, 0.0, gate=False, P_ref=-p_m, Phi=phi)
    assert st == EkfStatus.S_NOT_PD
    assert np.array_equal(ekf.x, x_k) and np.array_equal(ekf.P, p_k)
    # a negative variance is no measurement at all
    assert ekf.update(1.0, h, -1.0, gate=False) == EkfStatus.BAD_INPUT
    # vector: S not positive definite (one direction with R cancelling H P H')
    H = np.vstack([h, rng.standard_normal(N)])
    R = np.diag([-2.0 * s_h, 1.0])
    assert ekf.update(np.array([1.0, 2.0]), H, R, gate=False) == EkfStatus.S_NOT_PD
    assert np.array_equal(ekf.x, x_k) and np.array_equal(ekf.P, p_k)
    # the same rows with a positive R are applied
    assert ekf.update(np.array([1.0, 2.0]), H, np.eye(2), gate=False) == EkfStatus.OK
    assert not np.array_equal(ekf.x, x_k)
