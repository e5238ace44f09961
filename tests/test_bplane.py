"""B-plane (flightnav.bplane) against hyperbolas built by hand and flown with scipy's DOP853.

Independent reference: the hyperbola is constructed from its periapsis with textbook formulas
(r_p from b and v_inf, e = 1 + r_p v_inf^2 / mu, periapsis direction from S_hat and B_hat), then
integrated backwards with scipy.integrate.solve_ivp (DOP853, two-body); the B-plane code only ever
sees the integrated state. The geometric check takes the far-out integrated position and measures
its offset from the line along S_hat directly.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ephemeris.constants import DAY_S
from flightnav.bplane import BPlaneStatus, bplane, mars_pole_icrf, planet_relative_bplane

MU_MARS = 4.282_837_58e13


def _two_body(t, y):
    r = y[:3]
    return np.concatenate([y[3:], -MU_MARS * r / np.linalg.norm(r) ** 3])


def _fly_back(r_p, v_p, dt_s):
    sol = solve_ivp(_two_body, (0.0, -dt_s), np.concatenate([r_p, v_p]), method="DOP853",
                    rtol=1e-13, atol=1e-6)
    assert sol.success
    return sol.y[:3, -1], sol.y[3:, -1]


def _hand_hyperbola(v_inf, bt, br, s_hat, pole):
    """Periapsis state of the hyperbola with asymptote S_hat and B = bt T_hat + br R_hat."""
    t_hat = np.cross(s_hat, pole)
    t_hat /= np.linalg.norm(t_hat)
    r_hat = np.cross(s_hat, t_hat)
    b_vec = bt * t_hat + br * r_hat
    b = np.linalg.norm(b_vec)
    b_hat = b_vec / b
    r_p = MU_MARS / v_inf**2 * (math.sqrt(1.0 + (b * v_inf**2 / MU_MARS) ** 2) - 1.0)
    e = 1.0 + r_p * v_inf**2 / MU_MARS
    s = math.sqrt(1.0 - 1.0 / e**2)
    p_hat = s_hat / e + s * b_hat                 # periapsis direction
    h_hat = np.cross(b_hat, s_hat)
    q_hat = np.cross(h_hat, p_hat)
    v_p = math.sqrt(v_inf**2 + 2.0 * MU_MARS / r_p)
    return r_p * p_hat, v_p * q_hat, r_p


ECL_POLE = np.array([0.0, -0.397777156, 0.917482062])


@pytest.mark.parametrize("bt, br", [(7.0e6, -2.0e6), (-4.0e6, 9.5e6), (3.0e5, 1.2e7)])
def test_bplane_matches_hand_hyperbola_after_dop853(bt, br):
    """B.T, B.R, v_inf, r_p and time to periapsis of a hand-built hyperbola flown back 2 days."""
    s_hat = np.array([0.3, -0.8, 0.2])
    s_hat /= np.linalg.norm(s_hat)
    v_inf = 2716.9
    rp_vec, vp_vec, r_p = _hand_hyperbola(v_inf, bt, br, s_hat, ECL_POLE)
    r, v = _fly_back(rp_vec, vp_vec, 2 * DAY_S)
    bp = bplane(r, v, MU_MARS, "ecliptic")
    assert bp.status == BPlaneStatus.OK
    assert abs(bp.b_dot_t_m - bt) < 1e-2 and abs(bp.b_dot_r_m - br) < 1e-2
    assert abs(bp.v_inf_mps - v_inf) < 1e-8
    assert abs(bp.periapsis_radius_m - r_p) < 1e-2
    assert abs(bp.time_to_periapsis_s - 2 * DAY_S) < 1e-4
    assert np.allclose(bp.s_hat, s_hat, atol=1e-12)


def test_bplane_geometric_far_asymptote():
    """Far out (400 days back), the craft's offset from the S_hat line through Mars tends to B and
    its distance along -S_hat grows like v_inf t: geometric, no conic formulas on this side."""
    s_hat = np.array([-0.5, 0.1, 0.85])
    s_hat /= np.linalg.norm(s_hat)
    rp_vec, vp_vec, _ = _hand_hyperbola(3000.0, 5.0e6, 4.0e6, s_hat, ECL_POLE)
    r_near, v_near = _fly_back(rp_vec, vp_vec, 1 * DAY_S)
    r_far, v_far = _fly_back(rp_vec, vp_vec, 400 * DAY_S)
    offset = r_far - (r_far @ s_hat) * s_hat
    bp = bplane(r_near, v_near, MU_MARS)
    b_vec = bp.b_dot_t_m * bp.t_hat + bp.b_dot_r_m * bp.r_hat
    # residual curvature of the trajectory at 1e11 m: b * mu/(r v^2) ~ 5e6 * 1e-4 -> < 1 km
    assert np.linalg.norm(offset - b_vec) < 1.0e3
    assert np.allclose(v_far / np.linalg.norm(v_far), bp.s_hat, atol=1e-4)


def test_reference_frames_and_right_handedness():
    """T_hat is normal to the chosen pole, (S, T, R) right-handed, |B| independent of the pole."""
    s_hat = np.array([0.6, 0.6, -0.3])
    s_hat /= np.linalg.norm(s_hat)
    rp_vec, vp_vec, _ = _hand_hyperbola(2500.0, 6.0e6, 1.0e6, s_hat, ECL_POLE)
    r, v = _fly_back(rp_vec, vp_vec, DAY_S)
    t_s = 8.7e8
    ecl = bplane(r, v, MU_MARS, "ecliptic")
    mq = bplane(r, v, MU_MARS, "mars_equator", t_s)
    pole = mars_pole_icrf(t_s)
    assert abs(mq.t_hat @ pole) < 1e-14 and abs(ecl.t_hat @ ECL_POLE) < 1e-9
    for bp in (ecl, mq):
        assert np.allclose(np.cross(bp.s_hat, bp.t_hat), bp.r_hat, atol=1e-15)
    assert math.hypot(ecl.b_dot_t_m, ecl.b_dot_r_m) == pytest.approx(
        math.hypot(mq.b_dot_t_m, mq.b_dot_r_m), rel=1e-12)
    # Mars pole: RA 317.68 deg, Dec 52.89 deg at J2000 (IAU 2009)
    p0 = mars_pole_icrf(0.0)
    assert math.degrees(math.asin(p0[2])) == pytest.approx(52.88650, abs=1e-9)


def test_ltof_and_planet_relative():
    """LTOF exceeds the true (DOP853-flown, 2.4 d) time to periapsis, since gravity speeds the
    craft above v_inf, by a few percent at SOI distance; SSB offsets of the planet cancel."""
    s_hat = np.array([0.0, 0.6, 0.8])
    rp_vec, vp_vec, _ = _hand_hyperbola(2716.9, 6.0e6, -3.0e6, s_hat, ECL_POLE)
    r, v = _fly_back(rp_vec, vp_vec, 2.4 * DAY_S)
    bp = bplane(r, v, MU_MARS)
    assert 0.0 < bp.ltof_s - 2.4 * DAY_S < 0.1 * 2.4 * DAY_S
    mars_r, mars_v = np.array([2.0e11, -1.0e10, 3e9]), np.array([1.0e4, 2.3e4, 1.1e4])
    bq = planet_relative_bplane(r + mars_r, v + mars_v, mars_r, mars_v, MU_MARS)
    assert abs(bq.b_dot_r_m - bp.b_dot_r_m) < 1e-3


def test_no_bplane_statuses():
    """Bound (elliptic) state, rectilinear state, NaN and an unknown reference give statuses."""
    r = np.array([1.0e7, 0.0, 0.0])
    assert bplane(r, np.array([0.0, 1000.0, 0.0]), MU_MARS).status == BPlaneStatus.NOT_HYPERBOLIC
    assert bplane(r, np.array([-5000.0, 0.0, 0.0]), MU_MARS).status == BPlaneStatus.DEGENERATE
    assert bplane(r * np.nan, r, MU_MARS).status == BPlaneStatus.DEGENERATE
    assert bplane(r, np.array([0.0, 5000.0, 0.0]), MU_MARS, "galactic").status == \
        BPlaneStatus.BAD_ARGUMENT
