"""Barycentring (flightnav.barycentre): delays, partials, clock -> TDB, reference epochs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ephemeris.constants import AU_M, C_MPS, PC_M
from ephemeris.timescales import MissionTime
from flightnav import barycentre as bc
from sim.truth.instrument import true_ssb_delay_s

N_HAT = np.array([0.3, -0.5, 0.812403840463596])
N_HAT = N_HAT / np.linalg.norm(N_HAT)
SUN = np.array([[-7.0e8, 3.0e8, 1.0e7]])


@pytest.mark.parametrize("dist_au", [1.0, 5.0, 30.0])
def test_delay_matches_exact_geometry_to_ns(dist_au):
    """Roemer + parallax (second order) against the exact spherical wavefront: the third-order
    term is below 3 ns for J0437-4715's 157 pc at 30 AU."""
    rng = np.random.default_rng(int(dist_au))
    u = rng.standard_normal((200, 3))
    r = dist_au * AU_M * u / np.linalg.norm(u, axis=1, keepdims=True)
    d = 157.0 * PC_M
    flight = bc.ssb_delay_s(r, np.broadcast_to(SUN, r.shape), N_HAT, 1.0 / d)
    exact = true_ssb_delay_s(r, np.broadcast_to(SUN, r.shape), N_HAT, d)
    assert np.max(np.abs(flight - exact)) < 3e-9
    # and the parallax term is really in: without it the error is microseconds to milliseconds
    no_par = bc.ssb_delay_s(r, np.broadcast_to(SUN, r.shape), N_HAT, 0.0)
    assert np.max(np.abs(no_par - exact)) > 1e-6


def test_delay_sizes_match_physics_notes():
    """docs/physics.md section 1: 499 s per AU; J0437 parallax 7.7 us at 1 AU (perpendicular)."""
    r_par = np.array([AU_M * N_HAT])
    assert bc.ssb_delay_s(r_par, SUN, N_HAT, 0.0)[0] == pytest.approx(499.005, abs=0.01)
    perp = np.cross(N_HAT, [0.0, 0.0, 1.0])
    perp = AU_M * perp / np.linalg.norm(perp)
    d = 157.0 * PC_M
    par = bc.ssb_delay_s(perp[None], SUN, N_HAT, 1.0 / d) - bc.ssb_delay_s(perp[None], SUN,
                                                                          N_HAT, 0.0)
    assert -par[0] == pytest.approx(7.7e-6, rel=0.03)


def test_shapiro_near_the_sun():
    """Photon grazing the Sun at a few degrees: Shapiro term tens of microseconds (sign: late)."""
    sun = np.zeros((1, 3))
    # craft 1 AU from the Sun, pulsar 2 deg from the Sun as seen from the craft
    ang = np.radians(2.0)
    r = np.array([[-AU_M, 0.0, 0.0]])
    n = np.array([np.cos(ang), np.sin(ang), 0.0])
    far = np.array([[AU_M, 0.0, 0.0]])     # opposite side: pulsar behind the craft
    d_near = bc.ssb_delay_s(r, sun, n, 0.0) - r @ n / C_MPS
    d_far = bc.ssb_delay_s(far, sun, n, 0.0) - far @ n / C_MPS
    assert 40e-6 < float((d_far - d_near)[0]) < 90e-6


def test_partials_match_finite_differences():
    r = np.array([1.2 * AU_M, -0.4 * AU_M, 0.1 * AU_M])
    sun = SUN[0]
    d = 157.0 * PC_M
    jac = bc.delay_partials_s_per_m(r, sun, N_HAT, 1.0 / d)
    h = 1.0e5
    fd = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd[i] = (bc.ssb_delay_s((r + e)[None], SUN, N_HAT, 1.0 / d)[0]
                 - bc.ssb_delay_s((r - e)[None], SUN, N_HAT, 1.0 / d)[0]) / (2 * h)
    assert np.allclose(jac, fd, rtol=0, atol=1e-18)
    assert np.linalg.norm(jac * C_MPS - N_HAT) < 1e-5   # n/c dominates


def test_delay_series_fit_is_sub_picosecond_over_a_long_dwell():
    span = 1.0e5
    nodes = bc.chebyshev_nodes(span, 16)
    r0 = np.array([1.1 * AU_M, 0.3 * AU_M, -0.05 * AU_M])
    v = np.array([-5e3, 2.5e4, 1e3])
    accel = np.array([-6e-3, -1e-3, 0.0])

    def craft(x):
        x = np.asarray(x)[..., None]
        return r0 + v * x + 0.5 * accel * x * x
    poly = bc.DelayPolynomial(span, nodes, craft(nodes), np.broadcast_to(SUN, (16, 3)), N_HAT,
                              1.0 / (157.0 * PC_M))
    x = np.linspace(0, span, 5001)
    exact = bc.ssb_delay_s(craft(x), np.broadcast_to(SUN, (x.size, 3)), N_HAT,
                           1.0 / (157.0 * PC_M))
    assert np.max(np.abs(poly.evaluate(x) - exact)) < 1e-12


def test_clock_to_tdb_inverts_the_clock_model():
    """reading = (tau - tau_ref)(1 + d) in ns; TDB offset x = dtau + a1 x (docs/physics.md 2, 7)."""
    rng = np.random.default_rng(3)
    ref = 987_654_321_000_000_123
    drift, a1, a2 = 2e-11, -5.6e-9, 1e-17
    x = np.sort(rng.random(1000)) * 8e4
    dtau = x - (a1 * x + a2 * x * x)
    clock = ref + np.rint(dtau * (1 + drift) * 1e9).astype(np.int64)
    back = bc.clock_to_tdb_offsets(clock, ref, drift, [a1, a2])
    assert np.max(np.abs(back - x)) < 1e-9          # rounding of the readings: 0.5 ns
    out = np.empty(1000)
    assert bc.clock_to_tdb_offsets(clock, ref, drift, [a1, a2], out=out) is out


def test_reference_epoch_keeps_nanoseconds_after_years():
    t0 = MissionTime(820_000_000, 0.25)
    ref_ns = 3 * 365 * 86400 * 1_000_000_000 + 123_456_789        # three years of readings
    t = bc.reference_epoch(t0, ref_ns, clock_bias_s=2.5e-6, tdb_minus_tau_ref_s=0.4)
    expect_sec = 820_000_000 + 3 * 365 * 86400
    d_sec, d_frac = t.diff_parts(MissionTime(expect_sec, 0.0))
    got = float(d_sec) + float(d_frac)
    assert got == pytest.approx(0.25 + 0.123456789 - 2.5e-6 + 0.4, abs=1e-12)



@settings(max_examples=60, deadline=None)
@given(ref=st.integers(0, 2 ** 62), drift=st.floats(-1e-9, 1e-9), rate=st.floats(-3e-8, 3e-8),
       offset_ns=st.integers(0, 2 * 10 ** 14))
def test_clock_to_tdb_round_trip_property(ref, drift, rate, offset_ns):
    """For any reference reading, drift and Einstein rate, the offset of a reading comes back to
    the clock model's inverse within float64 rounding of a 2e5 s offset (< 0.1 ns)."""
    clock = np.array([ref + offset_ns], dtype=np.int64)
    x = bc.clock_to_tdb_offsets(clock, ref, drift, [rate])[0]
    dtau = offset_ns * 1e-9 / (1 + drift)
    assert abs(x - dtau / (1 - rate)) < 1e-10 + 1e-15 * abs(x)
