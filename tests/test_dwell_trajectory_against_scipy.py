"""The dwell trajectory buffer's interpolation against scipy, and its bounded capacity.

Truth: scipy.interpolate.CubicHermiteSpline (position from samples of r and v, its derivative
for the velocity) and scipy.interpolate.interp1d (linear, for TDB - tau), on unevenly spaced
samples of a curved made-up path; the buffer's documented capacity (append is False when full,
the sample dropped; reset empties it).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, interp1d

from ephemeris.timescales import MissionTime
from flightnav.interfaces import DwellTrajectory

T = np.array([0.0, 900.0, 2500.0, 3100.0, 5000.0])


def _path(t):
    w = 2e-4
    r = np.stack([1.5e11 * np.cos(w * t), 1.5e11 * np.sin(w * t), 3e5 * t], axis=-1)
    v = np.stack([-1.5e11 * w * np.sin(w * t), 1.5e11 * w * np.cos(w * t), 3e5 + 0 * t], axis=-1)
    return r, v


@pytest.fixture()
def filled():
    traj = DwellTrajectory(len(T) + 1)
    traj.reset(MissionTime(100, 0.5))
    r, v = _path(T)
    for t, ri, vi, d in zip(T, r, v, 1e-9 * T ** 1.5):
        assert traj.append(t, ri, vi, d)
    return traj


def test_position_and_velocity_are_scipys_cubic_hermite(filled):
    r, v = _path(T)
    spline = CubicHermiteSpline(T, r, v, axis=0)
    t = np.array([0.0, 10.0, 899.9, 900.0, 1700.0, 3099.0, 4999.0, 5000.0])
    assert np.allclose(filled.position_at(t), spline(t), rtol=1e-13, atol=1e-3)
    assert np.allclose(filled.velocity_at(t), spline(t, 1), rtol=1e-11, atol=1e-9)
    assert filled.position_at(1700.0).shape == (3,)


def test_tdb_minus_tau_is_linear_between_samples(filled):
    t = np.array([0.0, 450.0, 2600.0, 4999.0])
    want = interp1d(T, 1e-9 * T ** 1.5)(t)
    assert np.allclose(filled.tdb_minus_tau_at(t), want, rtol=1e-14, atol=0)


def test_a_full_buffer_drops_the_sample_and_reset_empties_it(filled):
    r, v = _path(np.array([6000.0, 7000.0]))
    assert filled.append(6000.0, r[0], v[0], 0.0) and filled.n == len(T) + 1
    assert not filled.append(7000.0, r[1], v[1], 0.0) and filled.n == len(T) + 1
    assert filled.t_s[-1] == 6000.0
    filled.reset(MissionTime(5, 0.0))
    assert filled.n == 0 and filled.ref_epoch.sec == 5
