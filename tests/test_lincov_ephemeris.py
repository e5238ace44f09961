"""Ephemeris offsets as consider parameters (`sim.analysis.lincov_ephemeris`).

Oracle: scipy's solve_ivp (DOP853) integrating point-mass gravity twice from the default
cruise's reference (days 20-275), once with the bodies where the onboard ephemeris puts them and
once with one body displaced by one of its terms (the Sun's constant, the Earth's and Moon's sine
at the year, Mars's cosine); the difference after 1 or 5 days against the linear response of the
forcing, carried by the free-fall transition [[I, t], [0, I]]. Displacements of 3,000-30,000 km
keep the integration error far below the difference and the response linear.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ephemeris.constants import DAY_S, GM_M3S2
from sim.analysis import lincov_ephemeris as le
from sim.analysis.lincov import run_lincov
from sim.analysis.lincov_inputs import build_inputs
from sim.scenario import schema
from sim.truth.mismatch import ORBIT_PERIOD_DAYS

BODIES = ("sun", "earth", "moon", "mars", "jupiter")


def _rhs(eph, t, y, shift):
    a = np.zeros(3)
    for b in BODIES:
        rho = y[:3] - (np.asarray(eph.position(b, t), float).reshape(3) + shift(b, t))
        a -= GM_M3S2[b] * rho / np.linalg.norm(rho) ** 3
    return np.concatenate([y[3:], a])


def _integrate(eph, x0, t0, t1, shift):
    sol = solve_ivp(lambda t, y: _rhs(eph, t, y, shift), (t0, t1), x0, method="DOP853",
                    rtol=1e-12, atol=1e-4)
    assert sol.success
    return sol.y[:, -1]


@pytest.fixture(scope="module")
def reference():
    """The default cruise's analysis (its reference trajectory at every cycle)."""
    inp = build_inputs(schema.load_default(), ephemeris_errors=True)
    return inp, run_lincov(inp)


# (body moved, which of its terms: 0 constant / 1 cos / 2 sin, amplitude m, start day, days,
# tolerance). Start days where the body's pull is felt but no body's gravity gradient bends the
# free-fall transition (day 0 is 0.9e6 km from the Earth): the Sun at day 60, the Earth at day
# 20, Mars at day 275.
CASES = [("sun", 0, 3.0e6, 60, 1.0, 0.01), ("sun", 0, 3.0e6, 60, 5.0, 0.02),
         ("earth", 2, 3.0e7, 20, 5.0, 0.02), ("earth", 2, 3.0e7, 20, 1.0, 0.005),
         ("mars", 1, 3.0e7, 275, 5.0, 0.02)]
# the one-day Earth case at 0.5 %: the Moon, which follows the Earth's offset, pulls ~1 % of
# the Earth's tidal field at day 20, so leaving it out is seen


@pytest.mark.parametrize("body, term, amp_m, start_day, days, tol", CASES)
def test_forcing_against_two_integrations(reference, body, term, amp_m, start_day, days, tol):
    """tol: the free-fall transition's neglect of the gravity gradient, (GM/r^3) t^2 ~ 1e-4
    over a day, 3e-3 over five, and the displacement's nonlinearity (<= 2e-3); over a day the
    position's own dt^2/2 share of the response (1/K of it) is 3 %, so the short span sees it."""
    inp, res = reference
    eph, cycle = inp.ephemeris, float(inp.config.cycle_s)
    k0 = int(start_day * DAY_S // cycle)
    x0, t0 = res.x_ref[k0, :6].copy(), float(res.t_s[k0])
    K = int(days * DAY_S // cycle)
    t_s = t0 + cycle * np.arange(K + 1)
    free = lambda b, t: np.zeros(3)                                # noqa: E731
    sol = solve_ivp(lambda t, y: _rhs(eph, t, y, free), (t_s[0], t_s[-1]), x0, method="DOP853",
                    rtol=1e-12, atol=1e-4, t_eval=t_s)
    xs = sol.y.T
    sig = {"sun": 0.3, "earth": 1.0, "mars": 2.0}
    groups, var, G = le.forcing(eph, sig, xs, t_s, cycle)
    assert [g[0] for g in groups] == ["ephemeris sun", "ephemeris earth", "ephemeris mars"]
    np.testing.assert_allclose(var[9:18], (1e3 ** 2) / 3.0)
    j = [g[0] for g in groups].index(f"ephemeris {body}")
    vec = amp_m * np.array([0.6, -0.48, 0.64])
    c = np.zeros(var.size)
    c[9 * j + 3 * term:9 * j + 3 * term + 3] = vec
    w = 2 * math.pi / (ORBIT_PERIOD_DAYS[body] * DAY_S)
    f = (lambda t: 1.0, lambda t: math.cos(w * t), lambda t: math.sin(w * t))[term]
    moved = {body} | ({"moon"} if body == "earth" else set())

    def shift(b, t):
        return vec * f(t) if b in moved else np.zeros(3)
    dx = _integrate(eph, x0, t_s[0], t_s[-1], shift) - _integrate(eph, x0, t_s[0], t_s[-1], free)
    lin = np.zeros(6)
    for k in range(K):
        tau = t_s[-1] - t_s[k + 1]
        g = G[k] @ c
        lin[:3] += g[:3] + tau * g[3:]
        lin[3:] += g[3:]
    assert np.linalg.norm(dx[:3]) > 20.0         # far above the integration error (~0.2 m)
    np.testing.assert_allclose(lin[:3], dx[:3], rtol=0, atol=tol * np.linalg.norm(dx[:3]))
    np.testing.assert_allclose(lin[3:], dx[3:], rtol=0, atol=tol * np.linalg.norm(dx[3:]))


def test_no_offsets_in_the_idealised_world():
    scn = schema.load("cruise_to_mars_idealised")
    assert le.offset_sigmas_km(scn) == {}
    assert set(le.offset_sigmas_km(schema.load_default())) == {"sun", "earth", "mars",
                                                               "jupiter"}


def test_reduced_forcing_keeps_the_open_loop_covariance(reference):
    """The reduction (per body, the parameter directions that matter) against the full 9 terms
    per body: the free-fall open-loop position covariance S C S^T at the cruise's end, and every
    10 days, equal to 1e-5 of its trace (what the dropped directions can carry: < 1e-6)."""
    inp, res = reference
    cycle = float(inp.config.cycle_s)
    sig = inp.true.ephemeris_error_km
    assert set(sig) == {"sun", "earth", "mars", "jupiter"}
    _, var, G = le.forcing(inp.ephemeris, sig, res.x_ref, res.t_s, cycle)
    groups, var_r, G_r = le.reduced_forcing(inp.ephemeris, sig, res.x_ref, res.t_s, cycle)
    assert G_r.shape[2] < G.shape[2] and np.all(var_r == 1.0)
    assert [g[0] for g in groups] == ["ephemeris sun", "ephemeris earth"]
    t = res.t_s
    for k_end in range(0, len(t) - 1, int(10 * DAY_S // cycle))[1:]:
        lever = (t[k_end] - t[1:k_end + 1])[:, None, None]

        def open_loop(Gx, v):
            s = (Gx[:k_end, 0:3] + lever * Gx[:k_end, 3:6]).sum(axis=0)       # (3, m)
            return (s * v) @ s.T
        full, red = open_loop(G, var), open_loop(G_r, var_r)
        assert np.max(np.abs(full - red)) < 1e-5 * np.trace(full)
