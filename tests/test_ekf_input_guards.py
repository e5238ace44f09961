"""NavEKF's input guards, each bad input alone (initialise, scalar and vector update).

Reference: the documented contract of `NavEKF.initialise` ("BAD_INPUT" for a wrong shape or a
non-finite value, NOT_PD for a covariance that is not positive definite) and of `NavEKF.update`
(Returns: OK ... or BAD_INPUT; a refused update keeps the prior). Each case spoils ONE input and
keeps every other valid, so a guard whose `and` became `or` (or whose test was dropped) lets
that case through and the test fails; the good case next to it shows the guard is not a blanket
refusal.
"""

import numpy as np
import pytest

from flightnav import ekf as E
from flightnav.status import EkfStatus

N = 5


def _filter():
    rng = np.random.default_rng(31)
    F = np.eye(N) + 0.05 * rng.normal(size=(N, N))
    Q = 1e-3 * np.eye(N)
    f = E.NavEKF(N, lambda x, t, dt: (0, F @ x, F), lambda dt: Q, gate_probability=0.997)
    A = rng.normal(size=(N, N))
    assert f.initialise(rng.normal(size=N), A @ A.T + N * np.eye(N)) == EkfStatus.OK
    return f, rng


def _good_init(rng):
    A = rng.normal(size=(N, N))
    return rng.normal(size=N), A @ A.T + N * np.eye(N)


@pytest.mark.parametrize("case", ["x_short", "P_wrong", "x_nan", "x_inf", "P_nan", "P_inf"])
def test_initialise_refuses_each_bad_input_alone(case):
    f, rng = _filter()
    x0, P0 = _good_init(rng)
    before_x, before_P = f.x.copy(), f.P.copy()
    if case == "x_short":
        x0 = x0[:-1]
    elif case == "P_wrong":
        P0 = P0[:-1, :-1]
    elif case.startswith("x_"):
        x0[2] = np.nan if case.endswith("nan") else np.inf
    else:
        P0[1, 1] = np.nan if case.endswith("nan") else np.inf
    assert f.initialise(x0, P0) == EkfStatus.BAD_INPUT
    assert f.x.tobytes() == before_x.tobytes() and f.P.tobytes() == before_P.tobytes()


def test_initialise_accepts_good_and_refuses_not_pd():
    f, rng = _filter()
    x0, P0 = _good_init(rng)
    assert f.initialise(x0, P0) == EkfStatus.OK
    np.testing.assert_array_equal(f.x, x0)
    assert f.initialise(x0, -P0) == EkfStatus.NOT_PD


@pytest.mark.parametrize("case", ["z_nan", "z_inf", "r_nan", "r_inf", "r_negative", "hx_nan",
                                  "hx_inf", "h_short", "h_nan"])
def test_scalar_update_refuses_each_bad_input_alone(case):
    f, rng = _filter()
    z, h, r, hx = 0.4, rng.normal(size=N), 0.5, 0.1
    if case == "z_nan":
        z = np.nan
    elif case == "z_inf":
        z = np.inf
    elif case == "r_nan":
        r = np.nan
    elif case == "r_inf":
        r = np.inf
    elif case == "r_negative":
        r = -1e-12
    elif case == "hx_nan":
        hx = np.nan
    elif case == "hx_inf":
        hx = -np.inf
    elif case == "h_short":
        h = h[:-1]
    else:
        h[0] = np.nan
    x0, P0 = f.x.copy(), f.P.copy()
    assert f.update(z, h, r, hx=hx, gate=False) == EkfStatus.BAD_INPUT
    assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P0.tobytes()


def test_scalar_update_accepts_a_positive_variance():
    # the update then moves x by K y with K = P h / (h P h + r) (hand derivation of the gain)
    f, rng = _filter()
    h = rng.normal(size=N)
    P, x = f.P.copy(), f.x.copy()
    z, hx = float(h @ x) + 0.3, float(h @ x)
    assert f.update(z, h, 0.5, hx=hx, gate=False) == EkfStatus.OK
    k = P @ h / (h @ P @ h + 0.5)
    np.testing.assert_allclose(f.x, x + k * 0.3, rtol=1e-10, atol=1e-12)


def test_scalar_update_with_zero_variance_passes_the_guard_and_is_not_pd():
    # r >= 0 is the guard's documented bound, so r = 0 is not BAD_INPUT; with r = 0 the Joseph
    # posterior has P_post h = (I - k h') P h = P h - P h = 0 (hand derivation), singular, so
    # the documented outcome is NOT_PD with the prior kept
    f, rng = _filter()
    h = rng.normal(size=N)
    x0, P0 = f.x.copy(), f.P.copy()
    assert f.update(float(h @ f.x) + 0.3, h, 0.0, hx=float(h @ f.x), gate=False) \
        == EkfStatus.NOT_PD
    assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P0.tobytes()


@pytest.mark.parametrize("case", ["H_cols", "z_len", "R_shape", "hx_len"])
def test_vector_update_refuses_each_wrong_shape_alone(case):
    f, rng = _filter()
    m = 2
    z, H, R, hx = rng.normal(size=m), rng.normal(size=(m, N)), np.eye(m), np.zeros(m)
    if case == "H_cols":
        H = H[:, :-1]
    elif case == "z_len":
        z = z[:1]
    elif case == "R_shape":
        R = np.eye(m + 1)
    else:
        hx = np.zeros(m + 1)
    x0, P0 = f.x.copy(), f.P.copy()
    assert f.update(z, H, R, hx=hx, gate=False) == EkfStatus.BAD_INPUT
    assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P0.tobytes()


@pytest.mark.parametrize("hx", [0.0, np.zeros(2)])
def test_vector_update_accepts_good_input_with_scalar_or_vector_hx(hx):
    # reference: the docstring (hx a float or an (m,) array); the result is the Kalman update
    # x + P H' (H P H' + R)^-1 (z - hx), computed here with numpy
    f, rng = _filter()
    z, H, R = rng.normal(size=2), rng.normal(size=(2, N)), np.eye(2)
    P, x = f.P.copy(), f.x.copy()
    assert f.update(z, H, R, hx=hx, gate=False) == EkfStatus.OK
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(f.x, x + K @ (z - np.broadcast_to(hx, (2,))), rtol=1e-9,
                               atol=1e-12)
