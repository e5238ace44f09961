"""NavEKF against an independent implementation: filterpy's `KalmanFilter`.

filterpy 2.0's `KalmanFilter.update` forms S = H P H' + R, K = P H' inv(S) and the Joseph form
P = (I - K H) P (I - K H)' + K R K' (as does `ExtendedKalmanFilter.update`); `predict` is
x = F x, P = F P F' + Q. On the same linear problem NavEKF must give the same posterior. NavEKF
also symmetrises P and never forms inv(S), so the two differ by rounding only: the stated
tolerance is 1e-11 of a standard deviation for x (|dx_i| / sqrt(P_ii)) and 1e-11 of a
correlation for P (|dP_ij| / sqrt(P_ii P_jj)). Rounding gives about 2e-13 here (P's condition
number ~1e8); an R off by one part in a million already gives 1e-10, and one TOA update moves the
state by more than 0.01 sigma.
"""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from flightnav.ekf import NavEKF
from flightnav.status import EkfStatus

TOLERANCE = 1e-11
DT_S = 600.0        # one cycle of the fixed transition


def _problem(n_state, seed):
    """A linearised XNAV problem: position/velocity, clock bias/drift (c b, c d), SRP scale and,
    for more than 9 states, constant extra states (pulsar-direction errors) seen by the TOAs."""
    rng = np.random.default_rng(seed)
    F = np.eye(n_state)
    F[0:3, 3:6] = DT_S * np.eye(3)
    F[6, 7] = DT_S
    sig0 = np.concatenate([[3e4] * 3, [0.3] * 3, [3e3, 3e-2, 0.1], [50.0] * (n_state - 9)])
    corr = np.eye(n_state) + 0.1 * rng.uniform(-1, 1, (n_state, n_state))
    corr = 0.5 * (corr + corr.T) @ (0.5 * (corr + corr.T)).T
    d = np.sqrt(np.diag(corr))
    P0 = (corr / np.outer(d, d)) * np.outer(sig0, sig0)
    qd = np.concatenate([[1e-2] * 3, [1e-9] * 3, [1.0, 1e-8, 1e-12], [1e-6] * (n_state - 9)])
    Q = np.diag(qd * DT_S)
    x0 = rng.normal(size=n_state) * sig0
    return rng, F, Q, P0, x0


def _toa_row(rng, n_state):
    """d(c dt)/dx of one pulsar TOA: the line of sight on r, -1 on c b, direction partials."""
    h = np.zeros(n_state)
    u = rng.normal(size=3)
    h[0:3] = u / np.linalg.norm(u)
    h[6] = -1.0
    h[9:] = rng.normal(size=n_state - 9) * (rng.uniform(size=n_state - 9) < 0.5)
    return h


def _pair(n_state, seed):
    rng, F, Q, P0, x0 = _problem(n_state, seed)
    ours = NavEKF(n_state, lambda x, t_s, dt_s: (0, F @ x, F), lambda dt_s: Q)
    assert ours.initialise(x0, P0) == EkfStatus.OK
    ref = KalmanFilter(dim_x=n_state, dim_z=1)
    ref.x, ref.P, ref.F, ref.Q = x0.reshape(-1, 1).copy(), P0.copy(), F.copy(), Q.copy()
    return rng, ours, ref


def _deviation(ours, ref):
    """Largest |dx_i| / sqrt(P_ii) and |dP_ij| / sqrt(P_ii P_jj) between the two filters."""
    sig = np.sqrt(np.diag(ref.P))
    dx = np.max(np.abs(ours.x - ref.x.ravel()) / sig)
    dp = np.max(np.abs(ours.P - ref.P) / np.outer(sig, sig))
    return dx, dp


@pytest.mark.parametrize("n_state", [9, 15])
def test_predictions_and_scalar_toa_updates_match_filterpy(n_state):
    rng, ours, ref = _pair(n_state, seed=n_state)
    moved = []
    for k in range(6):
        assert ours.predict(k * DT_S, DT_S) == EkfStatus.OK
        ref.predict()
        for _ in range(2):
            h = _toa_row(rng, n_state)
            r = 300.0 ** 2
            z = float(h @ ours.x) + rng.normal() * np.sqrt(float(h @ ours.P @ h) + r)
            x_before = ours.x.copy()
            assert ours.update(z, h, r, hx=float(h @ ours.x), gate=False) == EkfStatus.OK
            ref.update(np.array([[z]]), R=np.array([[r]]), H=h.reshape(1, -1))
            moved.append(np.max(np.abs(ours.x - x_before) / np.sqrt(np.diag(ours.P))))
            dx, dp = _deviation(ours, ref)
            assert dx < TOLERANCE and dp < TOLERANCE, (k, dx, dp)
    # the updates were not negligible next to the tolerance: the comparison can see one
    assert min(moved) > 1e3 * TOLERANCE
    np.testing.assert_array_equal(ours.x_post, ours.x)
    np.testing.assert_array_equal(ours.P_post, ours.P)


@pytest.mark.parametrize("n_state", [9, 15])
def test_vector_update_matches_filterpy(n_state):
    rng, ours, ref = _pair(n_state, seed=100 + n_state)
    ours.predict(0.0, DT_S)
    ref.predict()
    H = np.array([_toa_row(rng, n_state) for _ in range(3)])
    R = np.diag([300.0, 500.0, 800.0]) ** 2
    z = H @ ours.x + rng.normal(size=3) * 1e3
    assert ours.update(z, H, R, hx=H @ ours.x, gate=False) == EkfStatus.OK
    ref.update(z.reshape(-1, 1), R=R, H=H)
    dx, dp = _deviation(ours, ref)
    assert dx < TOLERANCE and dp < TOLERANCE, (dx, dp)


@pytest.mark.parametrize("n_state", [9, 15])
def test_gated_out_toa_leaves_ours_unchanged_while_ungated_filterpy_moves(n_state):
    rng, ours, ref = _pair(n_state, seed=200 + n_state)
    ours.predict(0.0, DT_S)
    ref.predict()
    h = _toa_row(rng, n_state)
    r = 300.0 ** 2
    sigma_innov = np.sqrt(float(h @ ours.P @ h) + r)
    z = float(h @ ours.x) + 10.0 * sigma_innov            # NIS 100: far outside the gate
    x_prior, P_prior = ours.x.copy(), ours.P.copy()
    dx, dp = _deviation(ours, ref)                          # equal before the measurement
    assert dx < TOLERANCE and dp < TOLERANCE, (dx, dp)
    assert ours.update(z, h, r, hx=float(h @ ours.x), gate=True) == EkfStatus.REJECTED_GATE
    ref.update(np.array([[z]]), R=np.array([[r]]), H=h.reshape(1, -1))
    np.testing.assert_array_equal(ours.x, x_prior)
    np.testing.assert_array_equal(ours.P, P_prior)
    assert ours.nis == pytest.approx(100.0, rel=1e-12)
    dx, dp = _deviation(ours, ref)
    assert dx > 1e6 * TOLERANCE and dp > 1e6 * TOLERANCE, (dx, dp)


def test_tolerance_sees_a_measurement_noise_off_by_one_part_in_a_million():
    """The comparison is tight enough to matter: R 1e-6 too large in ours is outside it."""
    rng, ours, ref = _pair(9, seed=9)
    ours.predict(0.0, DT_S)
    ref.predict()
    h = _toa_row(rng, 9)
    r = 300.0 ** 2
    z = float(h @ ours.x) + 500.0
    assert ours.update(z, h, r * (1.0 + 1e-6), hx=float(h @ ours.x), gate=False) == EkfStatus.OK
    ref.update(np.array([[z]]), R=np.array([[r]]), H=h.reshape(1, -1))
    dx, dp = _deviation(ours, ref)
    assert max(dx, dp) > TOLERANCE, (dx, dp)
