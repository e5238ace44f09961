"""Onboard dynamics: SSB frame, ICRF axes, SI units.

Forces (docs/physics.md section 6):

* point-mass gravity of the Sun, the planets (system barycentres) and the Moon, positions from the
  ephemeris the dynamics is given (dependency injection: the flight software passes the onboard
  Chebyshev product, tests and the simulator may pass a DE421 reader). In the SSB frame there is no
  indirect term: every body, the Sun included, pulls the craft directly.
* solar radiation pressure, cannonball model
  ``a = Cr P_sun(1 AU) (A/m) (AU / |r - r_sun|)^2 u``, ``u`` the unit vector Sun -> craft;
* optionally the 1PN (Schwarzschild) solar term in its standard heliocentric form
  ``a = GM/(c^2 d^3) [(4 GM/d - w^2) d + 4 (d.w) w]``, with ``d`` the Sun-craft vector and ``w``
  the craft velocity. The Sun's own SSB velocity (about 13 m/s) is neglected in ``w``: it changes
  the term (at most 1e-11 m/s^2 near 1 AU) by a few parts in 1e4.

Analytic partials: ``da/dr`` (gravity, SRP, 1PN), ``da/dv`` (1PN only; zero otherwise) and
``da/dCr``. The proper-time rate of docs/physics.md section 2 is here too, so the propagator can
integrate ``TDB - tau`` along the estimated trajectory.

The ephemeris object must offer ``bodies`` (tuple of names), ``gm_m3s2`` (array aligned with
``bodies``) and ``positions_into(t_s, out) -> status`` (0 = OK), as
``ephemeris.onboard.OnboardEphemeris`` does (docs/interfaces.md). ``start_s``/``end_s`` are used
when present to fail fast on epochs outside the product's window.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import AU_M, C_MPS, L_B, SRP_PRESSURE_1AU_NM2
from flightnav.status import DynamicsStatus

# Mean radii (m): a craft closer than this to a body's centre has hit it (point-mass gravity is
# then meaningless and a fixed-step integrator would return nonsense without noticing).
BODY_RADIUS_M = {"sun": 6.957e8, "mercury": 2.440e6, "venus": 6.052e6, "earth": 6.371e6,
                 "moon": 1.737e6, "mars": 3.390e6, "jupiter": 6.991e7, "saturn": 5.823e7,
                 "uranus": 2.536e7, "neptune": 2.462e7, "pluto": 1.188e6}

_C2 = C_MPS * C_MPS


def proper_time_rate_minus_one(r, v, body_positions, gm):
    """dTDB/dtau - 1 at the craft (docs/physics.md section 2).

    ``dTDB/dtau = (1 - L_B) (1 + (U + v^2/2)/c^2)`` with ``U = sum GM_i / |r - r_i|``.

    Parameters
    ----------
    r, v : ndarray (3,)
        Craft SSB position (m) and velocity (m/s).
    body_positions : ndarray (n_bodies, 3)
        SSB positions (m) of the bodies whose potential counts.
    gm : ndarray (n_bodies,)
        Their GM (m^3/s^2).

    Returns
    -------
    float
        dTDB/dtau - 1 (dimensionless, about -5e-9 for a craft at 1.5 AU).
    """
    d = r - body_positions
    u_pot = float(np.sum(gm / np.sqrt(np.einsum("ij,ij->i", d, d))))
    w = (u_pot + 0.5 * float(np.dot(v, v))) / _C2
    return w - L_B - L_B * w


def tdb_minus_tau_rate(rate_minus_one: float) -> float:
    """d(TDB - tau)/dTDB from dTDB/dtau - 1: ``1 - dtau/dTDB = (R - 1)/R``."""
    return rate_minus_one / (1.0 + rate_minus_one)


class Dynamics:
    """Craft acceleration and its partials for the onboard propagator.

    Parameters
    ----------
    ephemeris
        Object with ``bodies``, ``gm_m3s2``, ``positions_into(t_s, out) -> status``.
    area_to_mass_m2kg : float
        Cannonball cross-section over mass (m^2/kg).
    cr : float
        Radiation-pressure coefficient used when Cr is not a state (a priori value).
    srp : bool
        Include solar radiation pressure.
    relativity : bool
        Include the 1PN solar term.
    bodies : sequence of str, optional
        Subset of ``ephemeris.bodies`` that attract the craft (default: all). ``"sun"`` must be in
        it whenever SRP or relativity is on.

    Notes
    -----
    All work arrays are allocated here; :meth:`evaluate` writes into caller-owned outputs and
    allocates only numpy temporaries of fixed size.
    """

    def __init__(self, ephemeris, area_to_mass_m2kg: float = 0.01, cr: float = 1.2,
                 srp: bool = True, relativity: bool = True, bodies=None):
        names = tuple(ephemeris.bodies)
        gm_all = np.asarray(ephemeris.gm_m3s2, dtype=np.float64)
        if gm_all.shape != (len(names),):
            raise ValueError(f"ephemeris.gm_m3s2 has shape {gm_all.shape}, expected ({len(names)},)"
                             " aligned with ephemeris.bodies")
        chosen = names if bodies is None else tuple(bodies)
        unknown = [b for b in chosen if b not in names]
        if unknown:
            raise ValueError(f"bodies {unknown} not in the ephemeris ({', '.join(names)})")
        if (srp or relativity) and "sun" not in chosen:
            raise ValueError("SRP and relativity need 'sun' among the attracting bodies")
        if not (np.isfinite(area_to_mass_m2kg) and area_to_mass_m2kg >= 0.0):
            raise ValueError(f"area_to_mass_m2kg must be finite and >= 0, got {area_to_mass_m2kg}")
        if not np.isfinite(cr):
            raise ValueError(f"cr must be finite, got {cr}")
        self.ephemeris = ephemeris
        self.bodies = names
        self.area_to_mass_m2kg = float(area_to_mass_m2kg)
        self.cr = float(cr)
        self.srp = bool(srp)
        self.relativity = bool(relativity)
        self.start_s = float(getattr(ephemeris, "start_s", -np.inf))
        self.end_s = float(getattr(ephemeris, "end_s", np.inf))
        mask = np.array([b in chosen for b in names])
        # Bodies outside `chosen` get GM 0: same array shapes, no branching in the inner loop.
        self.gm = np.where(mask, gm_all, 0.0)
        self.gm_all = gm_all
        self.sun_index = names.index("sun") if "sun" in names else -1
        self.gm_sun = float(gm_all[self.sun_index]) if self.sun_index >= 0 else 0.0
        # SRP strength per unit Cr at distance d: k_srp * d_vec / d^3.
        self.k_srp = SRP_PRESSURE_1AU_NM2 * self.area_to_mass_m2kg * AU_M * AU_M
        n = len(names)
        self.body_positions = np.zeros((n, 3))
        self._d = np.zeros((n, 3))
        self._eye3 = np.eye(3)
        self.radius_m = np.array([BODY_RADIUS_M.get(b, 0.0) for b in names])

    # -- the inner-loop call --------------------------------------------------------------------
    def evaluate(self, t_s: float, r, v, cr: float, a_out, dadr_out=None, dadv_out=None,
                 dadcr_out=None, want_potential: bool = False):
        """Acceleration (and partials) at TDB ``t_s``.

        Parameters
        ----------
        t_s : float
            TDB seconds since J2000.
        r, v : ndarray (3,)
            SSB position (m), velocity (m/s).
        cr : float
            Radiation-pressure coefficient to use.
        a_out : ndarray (3,)
            Receives the acceleration (m/s^2).
        dadr_out, dadv_out : ndarray (3, 3), optional
            Receive ``da/dr`` (1/s^2) and ``da/dv`` (1/s) when given.
        dadcr_out : ndarray (3,), optional
            Receives ``da/dCr`` (m/s^2).
        want_potential : bool
            Also compute ``dTDB/dtau - 1``.

        Returns
        -------
        status : int
            0 OK, 2 epoch outside the ephemeris window, 3 inside a body (outputs then undefined).
        rate_minus_one : float
            ``dTDB/dtau - 1`` when ``want_potential`` (else 0.0).
        """
        if self.ephemeris.positions_into(t_s, self.body_positions) != 0:
            return DynamicsStatus.EPHEMERIS_WINDOW, 0.0
        d = self._d
        np.subtract(r, self.body_positions, out=d)
        d2 = np.einsum("ij,ij->i", d, d)
        dn = np.sqrt(d2)
        if np.any(dn < self.radius_m):
            return DynamicsStatus.INSIDE_BODY, 0.0
        inv_d3 = self.gm / (d2 * dn)
        np.dot(inv_d3, d, out=a_out)
        np.negative(a_out, out=a_out)
        if dadr_out is not None:
            w5 = 3.0 * inv_d3 / d2
            np.dot(d.T * w5, d, out=dadr_out)
            dadr_out -= np.sum(inv_d3) * self._eye3
        if dadv_out is not None:
            dadv_out[...] = 0.0
        rate = 0.0
        if want_potential:
            w = (float(np.dot(self.gm_all, 1.0 / dn)) + 0.5 * float(np.dot(v, v))) / _C2
            rate = w - L_B - L_B * w
        s = self.sun_index
        if self.srp or self.relativity:
            ds = d[s]
            dsn = float(dn[s])
            ds2 = float(d2[s])
        if self.srp:
            unit_srp = (self.k_srp / (ds2 * dsn)) * ds      # per unit Cr
            a_out += cr * unit_srp
            if dadcr_out is not None:
                dadcr_out[...] = unit_srp
            if dadr_out is not None:
                k = cr * self.k_srp / (ds2 * dsn)
                dadr_out += k * self._eye3 - (3.0 * k / ds2) * np.outer(ds, ds)
        elif dadcr_out is not None:
            dadcr_out[...] = 0.0
        if self.relativity:
            self._add_1pn(ds, dsn, v, a_out, dadr_out, dadv_out)
        return DynamicsStatus.OK, rate

    def _add_1pn(self, d, dn, w, a_out, dadr_out, dadv_out):
        mu = self.gm_sun
        s = mu / _C2
        w2 = float(np.dot(w, w))
        dw = float(np.dot(d, w))
        r3 = dn * dn * dn
        f = 4.0 * mu / (r3 * dn) - w2 / r3
        g = 4.0 * dw / r3
        a_out += s * (f * d + g * w)
        if dadr_out is not None:
            r5 = r3 * dn * dn
            df_dr = (-16.0 * mu / (r5 * dn) + 3.0 * w2 / r5) * d
            dg_dr = 4.0 * w / r3 - 12.0 * dw / r5 * d
            dadr_out += s * (f * self._eye3 + np.outer(d, df_dr) + np.outer(w, dg_dr))
        if dadv_out is not None:
            df_dv = -2.0 * w / r3
            dg_dv = 4.0 * d / r3
            dadv_out += s * (np.outer(d, df_dv) + g * self._eye3 + np.outer(w, dg_dv))

    # -- conveniences (allocate; not for the inner loop) -----------------------------------------
    def acceleration(self, t_s: float, r, v, cr: float | None = None):
        """Acceleration (m/s^2) at one epoch; raises ValueError outside the ephemeris window."""
        a = np.zeros(3)
        status, _ = self.evaluate(float(t_s), np.asarray(r, float), np.asarray(v, float),
                                  self.cr if cr is None else float(cr), a)
        if status != DynamicsStatus.OK:
            raise ValueError(f"dynamics at {t_s} s TDB: "
                             + ("epoch outside the ephemeris window"
                                if status == DynamicsStatus.EPHEMERIS_WINDOW
                                else "position inside a body"))
        return a

    def partials(self, t_s: float, r, v, cr: float | None = None):
        """(a, da/dr, da/dv, da/dCr) at one epoch (allocating convenience for tests and tools)."""
        a = np.zeros(3)
        dadr = np.zeros((3, 3))
        dadv = np.zeros((3, 3))
        dadcr = np.zeros(3)
        status, _ = self.evaluate(float(t_s), np.asarray(r, float), np.asarray(v, float),
                                  self.cr if cr is None else float(cr), a, dadr, dadv, dadcr)
        if status != DynamicsStatus.OK:
            raise ValueError(f"dynamics at {t_s} s TDB: status {status} (2: outside the ephemeris "
                             "window, 3: inside a body)")
        return a, dadr, dadv, dadcr


class NodeDynamics:
    """Vectorised forces at the M nodes of a Picard segment (same physics as :class:`Dynamics`).

    Body positions at the nodes are fetched once per segment (:meth:`load_nodes`); accelerations
    are then evaluated for all nodes in one pass per Picard iteration. Work arrays for ``m_nodes``
    nodes are allocated at construction.
    """

    def __init__(self, dynamics: Dynamics, m_nodes: int):
        self.dyn = dynamics
        self.m = int(m_nodes)
        nb = len(dynamics.bodies)
        self.P = np.zeros((self.m, nb, 3))
        # one vectorised pass over the nodes where the ephemeris offers it (the onboard product);
        # any other ephemeris (a test's analytic one) is asked node by node
        make = getattr(dynamics.ephemeris, "node_evaluator", None)
        self._nodes_eval = make(self.m) if make is not None else None
        self._d = np.zeros((self.m, nb, 3))
        self._d2 = np.zeros((self.m, nb))
        self._inv_d3 = np.zeros((self.m, nb))
        self._dn = np.zeros((self.m, nb))
        self._eye3 = np.eye(3)

    def load_nodes(self, t_nodes_s) -> int:
        """Body positions at the node epochs (the first ``len(t_nodes_s)`` rows); nonzero status
        if one is outside the ephemeris. Later calls use that many nodes."""
        m = len(t_nodes_s)
        if m > self.m:
            return DynamicsStatus.EPHEMERIS_WINDOW
        self._mu = m
        if self._nodes_eval is not None:
            if self._nodes_eval.positions_into(np.asarray(t_nodes_s, dtype=np.float64),
                                               self.P) != 0:
                return DynamicsStatus.EPHEMERIS_WINDOW
            return DynamicsStatus.OK
        eph = self.dyn.ephemeris
        for j in range(m):
            if eph.positions_into(float(t_nodes_s[j]), self.P[j]) != 0:
                return DynamicsStatus.EPHEMERIS_WINDOW
        return DynamicsStatus.OK

    def accelerations(self, R, V, cr: float, a_out) -> int:
        """Accelerations (m, 3) at node positions ``R`` and velocities ``V`` (m, 3) into ``a_out``.

        Returns 0, or ``DynamicsStatus.INSIDE_BODY`` when a node lies inside a body (``a_out``
        undefined).
        """
        dyn = self.dyn
        m = R.shape[0]
        d = self._d[:m]
        d2 = self._d2[:m]
        dn = self._dn[:m]
        inv_d3 = self._inv_d3[:m]
        np.subtract(R[:, None, :], self.P[:m], out=d)
        np.einsum("mbi,mbi->mb", d, d, out=d2)
        np.sqrt(d2, out=dn)
        if (dn < self.dyn.radius_m).any():         # (np.any without its wrapper: per node pass)
            return DynamicsStatus.INSIDE_BODY
        np.multiply(d2, dn, out=inv_d3)
        np.divide(dyn.gm, inv_d3, out=inv_d3)
        np.einsum("mb,mbi->mi", inv_d3, d, out=a_out)
        np.negative(a_out, out=a_out)
        if dyn.srp or dyn.relativity:
            s = dyn.sun_index
            ds = d[:, s, :]
            dsn = dn[:, s]
            ds3 = d2[:, s] * dsn
        if dyn.srp:
            a_out += (cr * dyn.k_srp / ds3)[:, None] * ds
        if dyn.relativity:
            mu = dyn.gm_sun
            w2 = np.einsum("mi,mi->m", V, V)
            dw = np.einsum("mi,mi->m", ds, V)
            f = 4.0 * mu / (ds3 * dsn) - w2 / ds3
            g = 4.0 * dw / ds3
            a_out += (mu / _C2) * (f[:, None] * ds + g[:, None] * V)
        return DynamicsStatus.OK

    def partials(self, R, V, cr: float, dadr_out, dadv_out=None, dadcr_out=None):
        """``da/dr`` (M,3,3), ``da/dv`` (M,3,3, 1PN only) and ``da/dCr`` (M,3) at the nodes.

        Uses the geometry of the last :meth:`accelerations` call (same R).
        """
        dyn = self.dyn
        m = R.shape[0]
        d = self._d[:m]
        d2m = self._d2[:m]
        dnm = self._dn[:m]
        inv_d3 = self._inv_d3[:m]
        w5 = 3.0 * inv_d3 / d2m                               # (m, nb)
        np.einsum("mb,mbi,mbj->mij", w5, d, d, out=dadr_out)
        dadr_out -= np.sum(inv_d3, axis=1)[:, None, None] * self._eye3
        if dadv_out is not None:
            dadv_out[...] = 0.0
        s = dyn.sun_index
        if dyn.srp or dyn.relativity:
            ds = d[:, s, :]
            dsn = dnm[:, s]
            ds2 = d2m[:, s]
            ds3 = ds2 * dsn
        if dyn.srp:
            k = dyn.k_srp / ds3                                 # per unit Cr
            if dadcr_out is not None:
                np.multiply(k[:, None], ds, out=dadcr_out)
            kc = cr * k
            dadr_out += kc[:, None, None] * self._eye3
            dadr_out -= (3.0 * kc / ds2)[:, None, None] * (ds[:, :, None] * ds[:, None, :])
        elif dadcr_out is not None:
            dadcr_out[...] = 0.0
        if dyn.relativity:
            mu = dyn.gm_sun
            sc = mu / _C2
            w2 = np.einsum("mi,mi->m", V, V)
            dw = np.einsum("mi,mi->m", ds, V)
            r3 = ds3
            r5 = r3 * ds2
            f = 4.0 * mu / (r3 * dsn) - w2 / r3
            g = 4.0 * dw / r3
            df_dr = (-16.0 * mu / (r5 * dsn) + 3.0 * w2 / r5)[:, None] * ds
            dg_dr = 4.0 * V / r3[:, None] - (12.0 * dw / r5)[:, None] * ds
            dadr_out += sc * (f[:, None, None] * self._eye3 + ds[:, :, None] * df_dr[:, None, :]
                              + V[:, :, None] * dg_dr[:, None, :])
            if dadv_out is not None:
                df_dv = -2.0 * V / r3[:, None]
                dg_dv = 4.0 * ds / r3[:, None]
                dadv_out += sc * (ds[:, :, None] * df_dv[:, None, :] + g[:, None, None] * self._eye3
                                  + V[:, :, None] * dg_dv[:, None, :])

    def rate_minus_one(self, V, out):
        """dTDB/dtau - 1 at the nodes (M,), from the last geometry and velocities ``V``."""
        m = V.shape[0]
        w = (np.einsum("b,mb->m", self.dyn.gm_all, 1.0 / self._dn[:m])
             + 0.5 * np.einsum("mi,mi->m", V, V)) / _C2
        np.multiply(w, 1.0 - L_B, out=out)
        out -= L_B
        return out
