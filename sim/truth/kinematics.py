"""Trajectories on the simulator side: the `Trajectory` protocol and a constant-velocity one.

A trajectory gives the craft's SSB position and velocity (ICRF, SI) at float TDB seconds since
J2000 and the accumulated difference between TDB and the craft's proper time (docs/physics.md
section 2), which the fake instrument needs to turn TDB photon arrival times into onboard clock
readings. `LinearTrajectory` serves the paper's static cases and the tests; the truth
propagator (`sim.truth.dynamics`) implements the same protocol.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ephemeris.constants import C_MPS, GM_M3S2, L_B
from ephemeris.planets import default_de421, GRAVITY_BODIES


@runtime_checkable
class Trajectory(Protocol):
    """What the simulator needs of a craft trajectory (float TDB seconds since J2000)."""

    t_start_s: float
    t_end_s: float

    def state(self, t_s):
        """(r_m, v_mps), shapes t.shape + (3,), SSB-centred ICRF."""

    def tdb_minus_tau_s(self, t_s):
        """Accumulated (TDB - t0) - (tau - tau0) in seconds at TDB epoch(s) t_s, t0 = t_start_s."""


def potential_m2s2(r_m, t_s, ephemeris=None, bodies=None):
    """Newtonian potential U = sum GM_i / |r - r_i| (m^2/s^2, positive) at r_m (..., 3)."""
    eph = ephemeris if ephemeris is not None else default_de421()
    bodies = GRAVITY_BODIES if bodies is None else bodies
    r_m = np.asarray(r_m, dtype=np.float64)
    u = np.zeros(r_m.shape[:-1])
    for body in bodies:
        rb, _ = eph.posvel(body, t_s)
        u += GM_M3S2[body] / np.linalg.norm(r_m - rb, axis=-1)
    return u


def einstein_rate(r_m, v_mps, t_s, ephemeris=None, bodies=None):
    """d(TDB - tau)/dTDB = 1 - dtau/dTDB for the craft, to order 1/c^2 (docs/physics.md section 2).

    dTDB/dtau = (1 - L_B)(1 + (U + v^2/2)/c^2), so dtau/dTDB - 1 = L_B - (U + v^2/2)/c^2 to
    first order and the returned rate is (U + v^2/2)/c^2 - L_B.
    """
    u = potential_m2s2(r_m, t_s, ephemeris, bodies)
    v2 = np.sum(np.asarray(v_mps) ** 2, axis=-1)
    return (u + 0.5 * v2) / C_MPS**2 - L_B


class LinearTrajectory:
    """Constant-velocity craft: r(t) = r0 + v (t - t_start).

    The proper-time offset `tdb_minus_tau_s` integrates `einstein_rate` along the straight line
    in the potential of the Sun and planets (DE421), tabulated on a node grid at construction and
    interpolated with cubic Hermite polynomials (the rate is known at each node).

    Parameters
    ----------
    r0_m, v_mps : array_like (3,)
        SSB position at `t_start_s` and the constant velocity (ICRF).
    t_start_s, t_end_s : float
        Span in TDB seconds since J2000; t_start_s is the proper-time zero point t0.
    node_step_s : float
        Spacing of the proper-time nodes.
    bodies : tuple of str or None
        Bodies in the potential (default: all of `ephemeris.planets.GRAVITY_BODIES`); an empty
        tuple gives a pure velocity (special-relativistic) rate.
    """

    def __init__(self, r0_m, v_mps, t_start_s, t_end_s, node_step_s=3600.0, bodies=None,
                 ephemeris=None):
        self.r0_m = np.asarray(r0_m, dtype=np.float64).reshape(3)
        self.v_mps = np.asarray(v_mps, dtype=np.float64).reshape(3)
        self.t_start_s = float(t_start_s)
        self.t_end_s = float(t_end_s)
        if not self.t_end_s > self.t_start_s:
            raise ValueError(f"LinearTrajectory: t_end_s={t_end_s} must exceed "
                             f"t_start_s={t_start_s}")
        n = max(2, int(np.ceil((self.t_end_s - self.t_start_s) / node_step_s)) + 1)
        self._nodes = np.linspace(self.t_start_s, self.t_end_s, n)
        r, v = self.state(self._nodes)
        if bodies is not None and len(bodies) == 0:
            rate = 0.5 * np.sum(v**2, axis=-1) / C_MPS**2 - L_B
        else:
            rate = einstein_rate(r, v, self._nodes, ephemeris, bodies)
        self._rate = rate
        # Integrate the node-to-node steps with Simpson's rule on the cubic through the endpoint
        # rates and a midpoint rate (exact for cubics).
        mid = 0.5 * (self._nodes[1:] + self._nodes[:-1])
        rm, vm = self.state(mid)
        if bodies is not None and len(bodies) == 0:
            rate_mid = 0.5 * np.sum(vm**2, axis=-1) / C_MPS**2 - L_B
        else:
            rate_mid = einstein_rate(rm, vm, mid, ephemeris, bodies)
        h = np.diff(self._nodes)
        steps = h / 6.0 * (rate[:-1] + 4.0 * rate_mid + rate[1:])
        self._value = np.concatenate([[0.0], np.cumsum(steps)])

    def state(self, t_s):
        t = np.asarray(t_s, dtype=np.float64)
        dt = (t - self.t_start_s)[..., None]
        r = self.r0_m + dt * self.v_mps
        v = np.broadcast_to(self.v_mps, r.shape).copy()
        return r, v

    def tdb_minus_tau_s(self, t_s):
        t = np.asarray(t_s, dtype=np.float64)
        if np.any(t < self.t_start_s - 1e-6) or np.any(t > self.t_end_s + 1e-6):
            raise ValueError(
                f"LinearTrajectory.tdb_minus_tau_s: epoch outside "
                f"{self.t_start_s}..{self.t_end_s} s")
        i = np.clip(np.searchsorted(self._nodes, t, side="right") - 1, 0, len(self._nodes) - 2)
        t0 = self._nodes[i]
        h = self._nodes[i + 1] - t0
        s = (t - t0) / h
        y0, y1 = self._value[i], self._value[i + 1]
        m0, m1 = self._rate[i] * h, self._rate[i + 1] * h
        s2 = s * s
        s3 = s2 * s
        return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0
                + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1)

    def rate(self, t_s):
        """d(TDB - tau)/dTDB at epoch(s) t_s (direct evaluation)."""
        r, v = self.state(t_s)
        return einstein_rate(r, v, t_s)
