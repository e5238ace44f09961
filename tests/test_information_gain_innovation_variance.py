"""The scheduler's innovation variance S = H P H' + R: R decides the choice when H P H' ~ R.

`tests/test_information_gain.py` compares with a brute-force Joseph update, but its random
rows give H P H' ~ 1e25 against R ~ 1, so a criterion that dropped R would choose the same.
Here the covariances are scaled so that H P H' and R are of one order, and the truth is
(a) the closed form of the scalar Kalman update of a diagonal P, exact in binary floating point
for the chosen numbers, and (b) numpy's explicit Joseph-form update for random cases.
"""

import math

import numpy as np
import pytest

from flightnav.information_gain import ScheduleStatus, choose_next


def test_the_better_measured_pulsar_wins_when_geometry_is_equal():
    """P = I (m^2): pulsars along x and y see the same geometry, so only R tells them apart.
    Scalar update along an axis: p+ = p R / (p + R); tr_pos after = 2 + R / (1 + R)."""
    P = np.eye(6)
    H = np.zeros((2, 6))
    H[0, 0] = H[1, 1] = 1.0
    R = np.array([[1.0], [0.25]])
    got = choose_next(P, H, R, np.ones((2, 1), bool), np.zeros(2, int), max_holdoff=10)
    assert got.status == ScheduleStatus.OK and (got.pulsar, got.dwell) == (1, 0)
    # 2 + 0.25 / 1.25 = 2.2; every operation is exact or correctly rounded: 1 ulp
    assert got.trace_pos_after == pytest.approx(2.2, rel=4e-16, abs=0.0)


def test_trace_after_is_the_scalar_update_with_r():
    """Single candidate along z, p = 4, R = 12: p+ = p R / (p + R) = 3, tr = 1 + 1 + 3 = 5
    (without R the trace would be 2)."""
    P = np.diag([1.0, 1.0, 4.0, 1.0])
    H = np.array([[0.0, 0.0, 1.0, 0.0]])
    got = choose_next(P, H, np.array([[12.0]]), np.ones((1, 1), bool), np.zeros(1, int), 3)
    assert got.trace_pos_after == 5.0                  # 4 - 16 / 16 ... exact in binary


def _joseph_trace(P, h, r):
    k = P @ h / (h @ P @ h + r)
    ikh = np.eye(P.shape[0]) - np.outer(k, h)
    return float(np.trace((ikh @ P @ ikh.T + r * np.outer(k, k))[:3, :3]))


@pytest.mark.parametrize("seed", range(12))
def test_matches_joseph_update_when_r_is_comparable(seed):
    """Random correlated P = D C D, rows H = u / D so that H P H' = O(1), and R in [0.2, 3]:
    the choice and the trace after it equal the explicit Joseph update's argmin."""
    rng = np.random.default_rng(seed)
    n, n_p = 8, 6
    d = np.array([3e3, 3e3, 3e3, 1e-2, 1e-2, 1e-2, 1e-6, 1e-11])
    a = rng.standard_normal((n, n))
    c = a @ a.T + n * np.eye(n)
    c /= np.sqrt(np.outer(np.diag(c), np.diag(c)))      # correlation matrix
    P = c * np.outer(d, d)
    H = rng.standard_normal((n_p, n)) / d / math.sqrt(n)
    R = rng.uniform(0.2, 3.0, (n_p, 1))
    hph = np.einsum("ia,ab,ib->i", H, P, H)
    assert np.all((hph > 0.05) & (hph < 50.0))          # the regime where R matters
    traces = [_joseph_trace(P, H[i], R[i, 0]) for i in range(n_p)]
    no_r = [float(np.trace(P[:3, :3]) - np.sum((P @ H[i])[:3] ** 2) / hph[i]) for i in range(n_p)]
    got = choose_next(P, H, R, np.ones((n_p, 1), bool), np.zeros(n_p, int), max_holdoff=100)
    assert got.pulsar == int(np.argmin(traces))
    # closed form vs Joseph form on traces ~1e7 m^2: rounding ~1e-16 relative per operation
    assert got.trace_pos_after == pytest.approx(min(traces), rel=1e-9, abs=0.0)
    # and the R-less criterion would be off by far more than the tolerance
    assert abs(no_r[got.pulsar] - min(traces)) > 1e-6 * min(traces)
