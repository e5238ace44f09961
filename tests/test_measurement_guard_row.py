"""The first-order measurement row (`flightnav.measurement.guard_row`) and the ambiguity guard's
predicted spread, where the sign of the position part matters: a covariance correlating position
along the pulsar with the clock bias.

Truth: the Roemer delay of a plane wave, t_ssb - t_craft = n . r / c (the geometric light time
from the craft to the SSB's wavefront through it), so the observed-minus-predicted TOA in metres
is z = c dt = -n . (r_true - r_est) + (c b_true - c b_est) to first order: the position enters
with the sign opposite to the clock bias. The spread of z under a covariance P is the variance of
that linear combination, written out here element by element.
"""

import numpy as np
import pytest

from ephemeris.constants import C_MPS
from flightnav import interfaces as itf
from flightnav import measurement as meas


def _roemer_z_m(n_hat, r_true, r_est, cb_true, cb_est):
    # a craft farther along n sees the pulse earlier by n . dr / c: the TOA it reads is early
    return -float(n_hat @ (r_true - r_est)) + (cb_true - cb_est)


def test_guard_row_is_the_roemer_jacobian():
    n_hat = np.array([0.6, -0.48, 0.64])
    row = np.zeros(9)
    meas.guard_row(n_hat, 9, row)
    r_est = np.array([1.1e11, -4.0e10, 2.0e10])
    dx = np.zeros(9)
    dx[itf.IDX_R] = [3.0e3, -1.0e3, 7.5e2]
    dx[itf.IDX_V] = [0.1, 0.2, -0.3]                     # velocity does not enter at one epoch
    dx[itf.IDX_CLOCK_BIAS] = 420.0
    want = _roemer_z_m(n_hat, r_est + dx[itf.IDX_R], r_est, dx[itf.IDX_CLOCK_BIAS], 0.0)
    assert row @ dx == pytest.approx(want, rel=1e-14, abs=0.0)
    assert np.count_nonzero(row) == 4


def test_ambiguity_ratio_with_position_clock_correlation():
    """n along z; var(r_z) = var(c b) = 1e10 m^2 with covariance +0.9e10 (the estimate's position
    error along n and its clock error move together, as a TOA fix leaves them): the spread of
    z = -r_z + c b is sqrt(2e10 - 1.8e10) = 44.7 km, not the 195 km a +n row would give."""
    n_hat = np.array([0.0, 0.0, 1.0])
    row = np.zeros(8)
    meas.guard_row(n_hat, 8, row)
    P = np.diag([1e6, 1e6, 1e10, 1.0, 1.0, 1.0, 1e10, 1.0])
    P[2, itf.IDX_CLOCK_BIAS] = P[itf.IDX_CLOCK_BIAS, 2] = 0.9e10
    sigma_z = np.sqrt(1e10 + 1e10 - 2 * 0.9e10)
    period = 1.5578e-3
    half_period_m = 0.5 * C_MPS * period
    want = 3.0 * sigma_z / half_period_m
    assert meas.ambiguity_ratio(P, row, period, 3.0) == pytest.approx(want, rel=1e-12, abs=0.0)


def test_noise_variance_defaults_add_no_direction_term():
    """Left out, the range and the direction error are zero: R is the TOA and model terms alone
    (a default range of 1 m, or a default error of 1 mas, would add a direction term of
    (1 m x 1 mas)^2 = 2.4e-17 m^2 to calls that give only the other one)."""
    assert meas.noise_variance_m2(0.0, 0.0, pos_err_mas=5.0) == 0.0
    assert meas.noise_variance_m2(0.0, 0.0, range_m=1.5e11) == 0.0
    assert meas.noise_variance_m2(1e-9, 0.0) == (C_MPS * 1e-9) ** 2


def test_ambiguity_ratio_at_metre_level_spread():
    """sqrt(H P H') below 1 m still counts: var(z) = 0.25 m^2 gives sigma 0.5 m exactly."""
    row = np.zeros(8)
    meas.guard_row(np.array([1.0, 0.0, 0.0]), 8, row)
    P = np.zeros((8, 8))
    P[0, 0] = 0.25
    period = 1e-3
    want = 3.0 * 0.5 / (0.5 * C_MPS * period)
    assert meas.ambiguity_ratio(P, row, period, 3.0) == pytest.approx(want, rel=1e-15, abs=0.0)


def test_ambiguity_ratio_of_a_rounding_negative_spread_is_zero_not_nan():
    """A covariance whose H P H' rounds below zero (position and clock errors nearly equal and
    fully correlated) has no spread to guard: the ratio is 0, not the NaN of sqrt(-v), which the
    navigator would take for an ambiguity and refuse the dwell."""
    row = np.zeros(8)
    meas.guard_row(np.array([0.0, 0.0, 1.0]), 8, row)
    P = np.zeros((8, 8))
    P[2, 2] = P[itf.IDX_CLOCK_BIAS, itf.IDX_CLOCK_BIAS] = 1.0
    P[2, itf.IDX_CLOCK_BIAS] = P[itf.IDX_CLOCK_BIAS, 2] = 1.0 + 1e-12
    assert float(row @ P @ row) < 0.0
    assert meas.ambiguity_ratio(P, row, 1e-3, 3.0) == 0.0
