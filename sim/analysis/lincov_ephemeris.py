"""The realistic world's ephemeris errors as consider parameters of the covariance analysis.

The world (`sim.truth.mismatch`) moves each body of `OFFSET_BODIES` off DE421 by a constant
vector plus a sinusoid at the body's orbital period, c + a cos(w t) + b sin(w t), each Cartesian
component of c, a, b ~ N(0, (amplitude / sqrt 3)^2) per seed; the Moon follows the Earth. The
flight keeps DE421, so its gravity is wrong by the tidal field of each offset: for a body b at
rho = r_craft - r_b,

    delta a = GM_b / |rho|^3 (I - 3 rho_hat rho_hat^T) delta r_b

(the gradient of -GM rho / |rho|^3 with respect to the body's position). Over one cycle of dt
seconds (dt << the orbital periods, and the gravity gradient's effect inside a cycle ~1e-7
relative) the state takes [dt^2 / 2; dt] delta a, so each cycle adds to the sensitivity
S = de/dc of the nine parameters of each body the (6, 9) block [dt^2 / 2; dt] T_b [I, cos I,
sin I] at the cycle's epoch. The same offsets move the Sun of the solar Shapiro delay: 2 GM_sun /
c^3 times a relative change ~ 300 m / 1 AU is ~2e-14 s, far below a TOA's noise, so the
measurement's own sensitivity to them is left out (stated here and in the README).
`tests/test_lincov_ephemeris.py` checks the forcing against two point-mass integrations by
scipy, with and without a displaced Sun.

Of the 9 terms per body few matter over a cruise of months (a sinusoid at Jupiter's 12 years is
a constant and a drift), so `reduced_forcing` keeps, per body, the directions of its parameter
space (unit-variance combinations, from the SVD of its forcing weighted by the free-fall lever
to the cruise's end, r(T) += G_r + (T - t) G_v) whose open-loop effect reaches `REL_TOL` of the
largest of any body: on the default cruise 12 of the 36 (the Earth's and the Sun's first six;
Mars and Jupiter none, their largest at 3.5e-4 and 1.9e-4 of the Earth's). What is dropped is
below 1e-3 of the largest in amplitude, 1e-6 in variance.
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.constants import DAY_S, GM_M3S2
from sim.truth.mismatch import FOLLOWS, OFFSET_BODIES, ORBIT_PERIOD_DAYS


def offset_sigmas_km(scn) -> dict:
    """Per body of `OFFSET_BODIES`: the 1-sigma amplitude (km) the scenario's world draws (0 in
    the idealised world)."""
    tr = scn.truth
    if tr.idealised:
        return {}
    out = {}
    for body in OFFSET_BODIES:
        amp = float(getattr(tr, f"ephemeris_error_{body}_km", 0.0) or 0.0)
        if amp > 0:
            out[body] = amp
    return out


def tidal_tensors(ephemeris, body: str, r_m: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """(K, 3, 3) d(acceleration)/d(position of `body` and its followers) at craft positions
    r_m (K, 3) and epochs t_s (K,)."""
    T = np.zeros((len(t_s), 3, 3))
    for b in (body,) + tuple(f for f, lead in FOLLOWS.items() if lead == body):
        rho = r_m - np.asarray(ephemeris.position(b, t_s), dtype=float).reshape(-1, 3)
        d = np.sqrt(np.einsum("ki,ki->k", rho, rho))
        u = rho / d[:, None]
        T += (GM_M3S2[b] / d ** 3)[:, None, None] * (np.eye(3) - 3.0 * u[:, :, None]
                                                      * u[:, None, :])
    return T


def body_terms(ephemeris, body: str, xs: np.ndarray, t_s: np.ndarray, cycle_s: float):
    """(T (K, 3, 3) tidal tensors at the cycles' starts, basis (K, 3): 1, cos, sin of the body's
    orbital period at the cycles' middles)."""
    T = tidal_tensors(ephemeris, body, xs[:-1, 0:3], t_s[:-1])
    w = 2.0 * math.pi / (ORBIT_PERIOD_DAYS[body] * DAY_S)
    wt = w * (t_s[:-1] + 0.5 * cycle_s)
    return T, np.stack([np.ones(len(wt)), np.cos(wt), np.sin(wt)], axis=1)


def forcing(ephemeris, sigmas_km: dict, xs: np.ndarray, t_s: np.ndarray, cycle_s: float):
    """(groups [(name, local indices)], variances (m,), G (K, 6, m)): the per-cycle addition to
    the sensitivity of [r, v] to the m = 9 x bodies parameters, in the order body by body,
    (c, a, b), x y z. xs (K + 1, >= 6) and t_s (K + 1,) are the reference's cycle epochs."""
    bodies = [b for b in OFFSET_BODIES if b in sigmas_km]
    K = len(t_s) - 1
    m = 9 * len(bodies)
    G = np.zeros((K, 6, m))
    var = np.zeros(m)
    groups = []
    for j, body in enumerate(bodies):
        T, basis = body_terms(ephemeris, body, xs, t_s, cycle_s)
        for p in range(3):
            cols = slice(9 * j + 3 * p, 9 * j + 3 * p + 3)
            Tf = T * basis[:, p, None, None]
            G[:, 0:3, cols] = 0.5 * cycle_s ** 2 * Tf
            G[:, 3:6, cols] = cycle_s * Tf
        var[9 * j:9 * j + 9] = (sigmas_km[body] * 1e3) ** 2 / 3.0
        groups.append((f"ephemeris {body}", list(range(9 * j, 9 * j + 9))))
    return groups, var, G


REL_TOL = 1e-3       # directions below this share of the largest open-loop effect are dropped


def reduced_forcing(ephemeris, sigmas_km: dict, xs: np.ndarray, t_s: np.ndarray,
                    cycle_s: float, rel_tol: float = REL_TOL):
    """`forcing` in unit-variance parameters, per body only the directions that matter (see the
    module docstring): (groups, variances (all 1), G (K, 6, r)). Built from each body's tidal
    tensors and its three basis functions without forming the full (K, 6, 9) block: the
    lever-weighted block is w_k T_k (x) f_k with w_k = dt^2 / 2 + (T - t_k+1) dt, so its Gram
    matrix is sum_k w_k^2 (f_k f_k^T) (x) (T_k^T T_k)."""
    bodies = [b for b in OFFSET_BODIES if b in sigmas_km]
    K = len(t_s) - 1
    if not bodies:
        return [], np.zeros(0), np.zeros((K, 6, 0))
    w2 = (0.5 * cycle_s ** 2 + (t_s[-1] - t_s[1:]) * cycle_s) ** 2
    per_body = []
    for body in bodies:
        T, f = body_terms(ephemeris, body, xs, t_s, cycle_s)
        f *= sigmas_km[body] * 1e3 / math.sqrt(3.0)            # unit-variance parameters
        TT = np.matmul(T.transpose(0, 2, 1), T).reshape(K, 9)            # (ij)
        ff = (f[:, :, None] * f[:, None, :]).reshape(K, 9) * w2[:, None]  # (pq)
        gram = (ff.T @ TT).reshape(3, 3, 3, 3).transpose(0, 2, 1, 3).reshape(9, 9)
        lam, V = np.linalg.eigh(gram)
        order = np.argsort(lam)[::-1]
        per_body.append((body, T, f, np.sqrt(np.maximum(lam[order], 0.0)), V[:, order]))
    top = max(float(sv[0]) for *_, sv, _ in per_body)
    groups, cols, m = [], [], 0
    for body, T, f, sv, V in per_body:
        keep = sv >= rel_tol * top
        r = int(keep.sum())
        if r == 0:
            continue
        # parameter index p * 3 + j (term p, axis j): X_k = sum_p f_kp T_k V[p block]
        # column p * 3 + j of (T (x) f)_k is f_kp T_k[:, j]
        Tf = (f[:, None, :, None] * T[:, :, None, :]).reshape(K, 3, 9)
        X = Tf @ V[:, keep]
        Gb = np.empty((K, 6, r))
        Gb[:, 0:3] = 0.5 * cycle_s ** 2 * X
        Gb[:, 3:6] = cycle_s * X
        groups.append((f"ephemeris {body}", list(range(m, m + r))))
        cols.append(Gb)
        m += r
    return groups, np.ones(m), np.concatenate(cols, axis=2)
