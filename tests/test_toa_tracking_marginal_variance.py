"""The tracked TOA's theta variance: the (theta, theta) element of the inverse observed
information when that information is positive definite, NaN (no estimate) when it is not.

Truth: numpy.linalg (independent): inv(J)[0, 0] for J = -hessian, and positive definiteness by
numpy's eigvalsh (every eigenvalue > 0; a singular J has a zero one); with the pulsed
share on its bound the share is fixed, so the variance is 1 / J[0, 0] (NaN unless J[0, 0] > 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flightnav.toa_tracking import _marginal_theta_variance

INFORMATIONS = [
    np.array([[4.0, 1.0], [1.0, 3.0]]),        # positive definite
    np.array([[4.0, 3.9], [3.9, 4.0]]),        # nearly singular, still positive definite
    np.array([[4.0, 5.0], [5.0, 3.0]]),        # both diagonals > 0, indefinite (det < 0)
    np.array([[2.0, 2.0], [2.0, 2.0]]),        # singular (det = 0)
    np.array([[-4.0, 1.0], [1.0, -3.0]]),      # negative definite (det > 0)
    np.array([[0.0, 0.0], [0.0, 1.0]]),        # no information on theta
]


def _positive_definite(j):
    return bool(np.linalg.eigvalsh(j).min() > 0.0)


@pytest.mark.parametrize("j", INFORMATIONS, ids=range(len(INFORMATIONS)))
def test_marginal_variance_is_the_inverse_information_or_nan(j):
    got = _marginal_theta_variance(-j, share_on_bound=False)
    if _positive_definite(j):
        assert got == pytest.approx(np.linalg.inv(j)[0, 0], rel=1e-12)
    else:
        assert math.isnan(got)


@pytest.mark.parametrize("j", INFORMATIONS, ids=range(len(INFORMATIONS)))
def test_on_the_share_bound_the_variance_is_one_over_the_theta_information(j):
    got = _marginal_theta_variance(-j, share_on_bound=True)
    if j[0, 0] > 0:
        assert got == 1.0 / j[0, 0]
    else:
        assert math.isnan(got)
