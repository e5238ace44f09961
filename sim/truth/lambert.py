"""Lambert's problem, universal variables (Bate, Mueller & White 1971 section 5.3; Curtis 2014
algorithm 5.2), single revolution, prograde or retrograde.

Written here rather than taken from a package: the porkchop search needs one function, and a
short solver tested against Curtis's Example 5.2 and against two-body propagation is cheaper than a
new dependency (poliastro is archived; hapsira, lamberthub and pykep were not evaluated). The
universal variable z is found by bracketing and bisection (the time of flight is monotonic in z
on the single-revolution branch), so it converges for every geometry except 0 or 180 degrees.
"""

from __future__ import annotations

import numpy as np

from ephemeris.errors import SolveError


class LambertError(SolveError, ValueError):
    """No single-revolution solution for the given geometry and time of flight."""


def _stumpff_c(z):
    if z > 1e-8:
        s = np.sqrt(z)
        return (1.0 - np.cos(s)) / z
    if z < -1e-8:
        s = np.sqrt(-z)
        return (np.cosh(s) - 1.0) / (-z)
    return 0.5 - z / 24.0 + z * z / 720.0


def _stumpff_s(z):
    if z > 1e-8:
        s = np.sqrt(z)
        return (s - np.sin(s)) / (s ** 3)
    if z < -1e-8:
        s = np.sqrt(-z)
        return (np.sinh(s) - s) / (s ** 3)
    return 1.0 / 6.0 - z / 120.0 + z * z / 5040.0


def lambert(r1, r2, tof_s: float, mu: float, prograde: bool = True, rtol: float = 1e-12):
    """Velocities (v1, v2) of the conic from ``r1`` to ``r2`` in ``tof_s`` about ``mu``.

    Parameters
    ----------
    r1, r2 : array (3,)
        Positions (m) relative to the central body.
    tof_s : float
        Time of flight (s), > 0.
    mu : float
        Gravitational parameter (m^3/s^2).
    prograde : bool
        Prograde (angular momentum along +z of the frame) or retrograde transfer.

    Returns
    -------
    v1, v2 : ndarray (3,)
        Velocities (m/s) at departure and arrival.
    """
    r1 = np.asarray(r1, float)
    r2 = np.asarray(r2, float)
    if not tof_s > 0:
        raise LambertError(f"time of flight must be > 0, got {tof_s}")
    n1 = np.linalg.norm(r1)
    n2 = np.linalg.norm(r2)
    cos_dnu = np.clip(np.dot(r1, r2) / (n1 * n2), -1.0, 1.0)
    cz = np.cross(r1, r2)[2]
    dnu = np.arccos(cos_dnu)
    if (prograde and cz < 0) or (not prograde and cz >= 0):
        dnu = 2.0 * np.pi - dnu
    if 1.0 - abs(cos_dnu) < 1e-12:
        raise LambertError("transfer angle of 0 or 180 degrees: transfer plane undefined")
    A = np.sin(dnu) * np.sqrt(n1 * n2 / (1.0 - cos_dnu))
    sqmu = np.sqrt(mu)

    def y_of(z):
        return n1 + n2 + A * (z * _stumpff_s(z) - 1.0) / np.sqrt(_stumpff_c(z))

    def tof_of(z):
        y = y_of(z)
        if y < 0:
            return -np.inf
        c = _stumpff_c(z)
        return ((y / c) ** 1.5 * _stumpff_s(z) + A * np.sqrt(y)) / sqmu

    # bracket: tof(z) increases monotonically with z on the single-revolution branch (z < 4 pi^2)
    # y < 0 (only for A > 0, at low z) counts as 'too short' so bisection moves away from it
    lo = -4.0 * np.pi ** 2
    while tof_of(lo) > tof_s and lo > -1e9:
        lo *= 2.0
    hi = 4.0 * np.pi ** 2 * (1.0 - 1e-6)
    if tof_of(lo) > tof_s or tof_of(hi) < tof_s:
        raise LambertError(f"time of flight {tof_s} s not reachable on one revolution")
    for _ in range(300):
        mid = 0.5 * (lo + hi)
        if tof_of(mid) < tof_s:
            lo = mid
        else:
            hi = mid
        if hi - lo < rtol * max(1.0, abs(mid)):
            break
    z = 0.5 * (lo + hi)
    y = y_of(z)
    f = 1.0 - y / n1
    g = A * np.sqrt(y / mu)
    gdot = 1.0 - y / n2
    v1 = (r2 - f * r1) / g
    v2 = (gdot * r2 - r1) / g
    return v1, v2
