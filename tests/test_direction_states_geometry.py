"""DirectionStates (flightnav/direction_states.py) against the geometry its notes state.

References, computed here from (ra, dec) with numpy: the sky basis e_ra = (-sin ra, cos ra, 0),
e_dec = (-sin dec cos ra, -sin dec sin ra, cos dec) (orthonormal, orthogonal to n); two angle
states per pulsar with a position error, in order after `first_index`, none for a pulsar without
one; prior variance POSERR^2 per axis (mas -> rad: pi / 648e6); the estimated direction
n + a e_ra + b e_dec normalised; the measurement row entries -(e_ra . r), -(e_dec . r), which are
the derivatives of the predicted range -n(a, b) . r at a = b = 0 (checked by central
differences of `estimated`); the proper motion moving the POSEPOCH direction linearly along the
sky basis, n(t) = normalised(n_pos + (t - POSEPOCH)(mu_a e_ra + mu_d e_dec)), only when on.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ephemeris.timescales import MissionTime
from flightnav.direction_states import DirectionStates

MAS = math.pi / 648e6


def _pulsar(ra, dec, pos_err, pm=(0.0, 0.0), posepoch_s=0.0):
    n = np.array([math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)])
    return SimpleNamespace(unit_vector_icrf=n, ra_rad=ra, dec_rad=dec, pos_err_mas=pos_err,
                           pm_ra_cosdec_rad_s=pm[0], pm_dec_rad_s=pm[1],
                           posepoch=MissionTime.from_seconds(posepoch_s))


def _basis(ra, dec):
    return (np.array([-math.sin(ra), math.cos(ra), 0.0]),
            np.array([-math.sin(dec) * math.cos(ra), -math.sin(dec) * math.sin(ra), math.cos(dec)]))


PULSARS = [(0.3, 0.4, 2.0), (2.0, -1.1, 0.0), (4.5, 0.05, 6.0), (1.0, 1.3, None)]


def test_indices_priors_and_sky_bases():
    ps = [_pulsar(*p) for p in PULSARS]
    ds = DirectionStates(ps, first_index=8, estimate=True)
    assert ds.index.tolist() == [8, -1, 10, -1] and ds.n_filter == 12
    assert ds.pos_err_mas.tolist() == [2.0, 0.0, 6.0, 0.0]
    for i, (ra, dec, _) in enumerate(PULSARS):
        e_ra, e_dec = _basis(ra, dec)
        assert np.allclose(ds.e_ra[i], e_ra, atol=1e-15) and np.allclose(ds.e_dec[i], e_dec, atol=1e-15)
        assert abs(e_ra @ ps[i].unit_vector_icrf) < 1e-15 and abs(e_dec @ ps[i].unit_vector_icrf) < 1e-15
    P = np.full((12, 12), 7.0)
    ds.set_prior(P)
    assert P[8, 8] == P[9, 9] == (2.0 * MAS) ** 2 and P[10, 10] == P[11, 11] == (6.0 * MAS) ** 2
    assert np.all(P[:8, :8] == 7.0) and P[8, 9] == 7.0           # only those diagonals written
    off = DirectionStates(ps, first_index=8, estimate=False)
    assert off.index.tolist() == [-1] * 4 and off.n_filter == 8


def test_estimated_direction_and_its_measurement_row():
    ps = [_pulsar(*p) for p in PULSARS]
    ds = DirectionStates(ps, first_index=8, estimate=True)
    x = np.zeros(12)
    x[8:12] = [3e-8, -2e-8, 1e-8, 4e-8]
    r = np.array([1.4e11, -3.0e10, 2.0e10])
    for i, (ra, dec, _) in enumerate(PULSARS):
        e_ra, e_dec = _basis(ra, dec)
        j = ds.index[i]
        n = ps[i].unit_vector_icrf
        if j < 0:
            assert np.array_equal(ds.estimated(i, x), n)
            row = np.full(12, 5.0)
            assert ds.fill_row(i, r, row) is False and np.all(row == 5.0)
            continue
        want = n + x[j] * e_ra + x[j + 1] * e_dec
        want /= np.linalg.norm(want)
        assert np.allclose(ds.estimated(i, x), want, rtol=0, atol=1e-15)
        row = np.zeros(12)
        assert ds.fill_row(i, r, row) is True
        assert row[j] == -(e_ra @ r) and row[j + 1] == -(e_dec @ r)
        assert np.count_nonzero(row) == 2
        # the derivatives of -n(a, b).r at 0 by central differences (h = 1e-9 rad)
        h = 1e-9
        for c in (0, 1):
            xp, xm = np.zeros(12), np.zeros(12)
            xp[j + c], xm[j + c] = h, -h
            d = (-(ds.estimated(i, xp).copy() @ r) + (ds.estimated(i, xm).copy() @ r)) / (2 * h)
            assert abs(d - row[j + c]) <= 1e-6 * np.linalg.norm(r)


def test_proper_motion_moves_the_posepoch_direction_only_when_on():
    mu = (2e-15, -3e-15)                       # rad/s (~13 and 19 mas/yr)
    t_pos = 1.0e8
    p = _pulsar(0.7, -0.3, 1.0, pm=mu, posepoch_s=t_pos)
    e_ra, e_dec = _basis(0.7, -0.3)
    on = DirectionStates([p], 8, True, proper_motion=True)
    t = t_pos + 8.0e8
    on.at_epoch(0, t)
    want = p.unit_vector_icrf + (t - t_pos) * (mu[0] * e_ra + mu[1] * e_dec)
    want /= np.linalg.norm(want)
    assert np.allclose(on.n_hat[0], want, rtol=0, atol=1e-15)
    assert np.linalg.norm(on.n_hat[0] - p.unit_vector_icrf) > 1e-6       # it really moved
    on.at_epoch(0, t_pos)                       # back at POSEPOCH: the catalogue direction
    assert np.allclose(on.n_hat[0], p.unit_vector_icrf, rtol=0, atol=1e-15)
    off = DirectionStates([p], 8, True, proper_motion=False)
    off.at_epoch(0, t)
    assert np.array_equal(off.n_hat[0], p.unit_vector_icrf)
