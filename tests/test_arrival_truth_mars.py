"""The truth's B-plane is taken about the truth's Mars (issue 21): DE421's plus the seed's offset.

References: geometry, not our B-plane code. Moving Mars by dr perpendicular to the incoming
asymptote moves the B-vector by -dr to first order (the asymptote stays where it is; the target
moves); at the SOI distance the hyperbola's bending changes that by far less than 1 %. And an
offset of zero changes nothing.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sim.analysis.arrival import truth_mars_offset
from sim.ground.guidance_load import _mars, bplane_km
from sim.truth.mismatch import TruthRealisation

T_B = 8.5e8            # TDB s since J2000 (2026-12), inside the truth ephemeris


def _approach_state():
    """An SSB state 5.8e5 km from DE421's Mars, coming in at 3 km/s with a ~8,000 km miss."""
    mr, mv, _gm = _mars(T_B)
    s_hat = np.array([0.6, -0.8, 0.0])
    miss = np.array([0.0, 0.0, 8.0e6]) + 3.0e6 * np.array([0.8, 0.6, 0.0])
    return mr - 5.8e8 * s_hat + miss, mv + 3.0e3 * s_hat


def test_a_zero_offset_changes_nothing():
    r, v = _approach_state()
    b0, _ = bplane_km(r, v, T_B)
    b1, _ = bplane_km(r, v, T_B, (np.zeros(3), np.zeros(3)))
    assert np.array_equal(b0, b1)


@pytest.mark.parametrize("axis", ["t_hat", "r_hat"])
def test_moving_mars_across_the_asymptote_moves_b_by_minus_the_offset(axis):
    r, v = _approach_state()
    b0, bp = bplane_km(r, v, T_B)
    dr = 30e3 * getattr(bp, axis)                      # 30 km along T or R
    b1, _ = bplane_km(r, v, T_B, (dr, np.zeros(3)))
    expected = b0 - np.array([dr @ bp.t_hat, dr @ bp.r_hat]) / 1e3
    assert np.allclose(b1, expected, atol=0.3)         # 1 % of 30 km
    assert np.linalg.norm(b1 - b0) > 29.0              # and it did move


def test_truth_mars_offset_is_the_realisations_mars_term():
    assert truth_mars_offset(SimpleNamespace(mismatch=None), T_B) is None
    zero = TruthRealisation(clock={}, distance_m={}, jupiter_shapiro=False,
                            offsets={"mars": (np.zeros(3), np.zeros(3), np.zeros(3))})
    assert truth_mars_offset(SimpleNamespace(mismatch=zero), T_B) is None
    c, a, b = np.array([1e3, 0, 0]), np.array([0, 2e3, 0]), np.array([0, 0, 3e3])
    real = TruthRealisation(clock={}, distance_m={}, jupiter_shapiro=False,
                            offsets={"mars": (c, a, b)})
    dr, dv = truth_mars_offset(SimpleNamespace(mismatch=real), T_B)
    # the realisation's model: c + a cos(w t) + b sin(w t), w from Mars' 687-day period (the
    # Earth's or Jupiter's terms, or another period, would differ by kilometres here)
    w = 2 * np.pi / (687.0 * 86400.0)
    assert np.allclose(dr, c + a * np.cos(w * T_B) + b * np.sin(w * T_B), rtol=0, atol=1e-6)
    assert np.allclose(dv, w * (b * np.cos(w * T_B) - a * np.sin(w * T_B)), rtol=1e-9,
                       atol=1e-15)
