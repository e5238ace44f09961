"""Truth propagator (simulator side): the craft's real motion and proper time.

Variable-step scipy DOP853 (rtol 1e-12 by default) on the full DE421 kernel, with force settings of
its own that the flight software does not know: the true radiation-pressure coefficient, an
optional unmodelled acceleration (constant and/or first-order Gauss-Markov, seeded) and scheduled
impulsive manoeuvres. The proper time of the craft is integrated along the way as the extra state
``TDB - tau`` (docs/physics.md section 2).

The accelerations are written here independently of ``flightnav.dynamics`` (same physics, separate
code), so that comparing the two propagators also checks the two implementations.

The result, :class:`TruthTrajectory`, implements the ``sim.truth.kinematics.Trajectory`` protocol of
docs/interfaces.md: ``t_start_s``, ``t_end_s``, ``state(t_s) -> (r_m, v_mps)`` and
``tdb_minus_tau_s(t_s)``, vectorised over float TDB seconds since J2000. Evaluation uses the
DOP853 dense output (7th-order polynomials per step, rewritten in the power basis), evaluated by
one Horner pass over all epochs and components at once, each epoch with its own step's
coefficients: a dwell's ~70 nodes take 0.08 ms, a million epochs about 0.15 s. Measured against integrations that end exactly at the epoch (cruise, rtol 1e-12): 2 mm to
6 cm in position, a few 1e-9 m/s in velocity, 1e-14 s in TDB - tau
(``tests/test_truth_propagator.py`` holds it below 1 m).

The integration announces each step's right-hand-side epochs before taking it
(`sim.truth.stage_epochs`), so the right-hand side evaluates what depends on the epoch alone (the
bodies' positions, the unmodelled acceleration) once per step for all of them, the same doubles
as per call; per call remain the craft-dependent terms.

The 1PN term uses the craft's SSB velocity in place of its heliocentric one, as the onboard
dynamics do (the Sun's 13 m/s changes the 1e-11 m/s^2 term by parts in 1e4).
"""

from __future__ import annotations

import functools
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from ephemeris.constants import (AU_M, BODY_RADII_KM, C_MPS, DAY_S, L_B,
                                 SRP_PRESSURE_1AU_NM2)
from ephemeris.errors import InputError
from ephemeris.planets import BODY_CHAINS, GRAVITY_BODIES, DE421, _as_jd, default_de421
from sim.truth.spk_positions import segment_position_km

_C2 = C_MPS * C_MPS


# ---- fast DE421 positions (same interface as ephemeris.onboard.OnboardEphemeris) ---------------

class DE421Positions:
    """DE421 Chebyshev evaluator with the onboard product's interface, for the truth and tests.

    ``positions_into(t_s, out)`` evaluates all gravity bodies in one vectorised pass over the SPK
    segments (about 30 us instead of 13 jplephem calls); ``positions_at(t_s)`` does it for many
    epochs at once (the truth's right-hand side: a DOP853 step's 15 epochs in one pass, the
    same doubles). Attributes as in docs/interfaces.md:
    ``bodies``, ``gm_m3s2``, ``start_s``, ``end_s``.
    """

    def __init__(self, de421: DE421 | None = None, bodies=GRAVITY_BODIES):
        de = de421 if de421 is not None else default_de421()
        self.bodies = tuple(bodies)
        self.gm_m3s2 = np.array([de.gm_m3s2[b] for b in self.bodies])
        segs = []
        for b in self.bodies:
            for key in BODY_CHAINS[b]:
                if key not in segs:
                    segs.append(key)
        self._segments = segs
        self._chain = np.zeros((len(self.bodies), len(segs)))
        for i, b in enumerate(self.bodies):
            for key in BODY_CHAINS[b]:
                self._chain[i, segs.index(key)] = 1.0
        ncoef = []
        inits, intlens, nrec, blocks = [], [], [], []
        for key in segs:
            init, intlen, coef = de._kernel[key]._data      # coef: (ncoef, 3, n) highest first
            coef = np.asarray(coef)[::-1]                    # c0 first
            ncoef.append(coef.shape[0])
            inits.append(float(init))
            intlens.append(float(intlen))
            nrec.append(coef.shape[2])
            blocks.append(np.transpose(coef, (2, 1, 0)))    # (n, 3, ncoef)
        kmax = max(ncoef)
        self._kmax = kmax
        total = sum(nrec)
        self._coef = np.zeros((total, 3, kmax))
        off = 0
        offsets = []
        for blk in blocks:
            n, _, k = blk.shape
            self._coef[off:off + n, :, :k] = blk * 1e3          # km -> m
            offsets.append(off)
            off += n
        self._offset = np.array(offsets, dtype=np.int64)
        self._nrec = np.array(nrec, dtype=np.int64)
        self._init = np.array(inits)
        self._intlen = np.array(intlens)
        self.start_s = float(np.max(self._init))
        self.end_s = float(np.min(self._init + self._intlen * self._nrec))
        nseg = len(segs)
        self._T = np.zeros((kmax, nseg))
        self._dT = np.zeros((kmax, nseg))
        self._seg_pos = np.zeros((nseg, 3))
        # the scalar path (`positions_into`; the flight model and the first right-hand sides of
        # an integration) works in these buffers and row views, made once: the per-call cost
        # is numpy's per-call overhead, not arithmetic
        self._T[0] = 1.0                                    # T_0; no one writes row 0
        self._T_rows = list(self._T)
        self._nrec_m1 = self._nrec - 1
        self._dt = np.empty(nseg)
        self._idx = np.empty(nseg, dtype=np.int64)
        self._s = np.empty(nseg)
        self._s2 = np.empty(nseg)
        self._rec = np.empty(nseg, dtype=np.int64)
        self._c = np.empty((nseg, 3, kmax))
        # `positions_at`'s chain sum: each body is one segment or the sum of two (the Earth and
        # the Moon: EMB + body), the two terms `np.dot(self._chain, ...)` adds (exactly: the
        # other terms are 0 x a position)
        self._coef_k = np.ascontiguousarray(np.transpose(self._coef, (2, 0, 1)))  # (kmax, rec, 3)
        chains = [np.flatnonzero(row) for row in self._chain]
        assert all(1 <= len(c) <= 2 for c in chains)
        self._first_seg = np.array([c[0] for c in chains], dtype=np.intp)
        self._two_seg_bodies = np.array([i for i, c in enumerate(chains) if len(c) == 2],
                                        dtype=np.intp)
        self._second_seg = np.array([c[1] for c in chains if len(c) == 2], dtype=np.intp)

    def _locate(self, t_s):
        idx = np.floor((t_s - self._init) / self._intlen).astype(np.int64)
        np.minimum(idx, self._nrec - 1, out=idx)
        s = 2.0 * (t_s - self._init - idx * self._intlen) / self._intlen - 1.0
        return idx, s

    def positions_into(self, t_s: float, out) -> int:
        """SSB positions (m) of ``bodies`` at TDB ``t_s`` into ``out`` (n_bodies, 3); 0 = OK.

        The operations of `_locate` and of the Chebyshev recurrence T_k = 2 s T_(k-1) - T_(k-2),
        in the same order, into preallocated buffers (the same doubles: `tests/
        test_truth_propagator.py` compares it bit for bit with `_locate` and the einsum)."""
        if not (self.start_s <= t_s <= self.end_s):
            return 1
        dt, idx, s, s2 = self._dt, self._idx, self._s, self._s2
        np.subtract(t_s, self._init, out=dt)
        np.divide(dt, self._intlen, out=s)
        np.floor(s, out=s)
        idx[...] = s                                        # astype(int64): exact (integral)
        np.minimum(idx, self._nrec_m1, out=idx)
        np.multiply(idx, self._intlen, out=s)               # (t - init - idx L) 2 / L - 1
        np.subtract(dt, s, out=s)
        np.multiply(2.0, s, out=s)
        np.divide(s, self._intlen, out=s)
        np.subtract(s, 1.0, out=s)
        rows = self._T_rows
        np.copyto(rows[1], s)
        np.multiply(2.0, s, out=s2)
        for k in range(2, self._kmax):
            tk = rows[k]
            np.multiply(s2, rows[k - 1], out=tk)
            np.subtract(tk, rows[k - 2], out=tk)
        np.add(self._offset, idx, out=self._rec)
        c = np.take(self._coef, self._rec, axis=0, out=self._c)      # (nseg, 3, kmax)
        np.einsum("sck,ks->sc", c, self._T, out=self._seg_pos)
        np.dot(self._chain, self._seg_pos, out=out)
        return 0

    def positions_at(self, t_s):
        """`positions_into` at many epochs at once: (n, n_bodies, 3) for the 1-d ``t_s``, the
        same doubles as one `positions_into` per epoch (None if an epoch is outside the kernel).

        Every element sees `positions_into`'s operations in its order: the location and the
        recurrence are elementwise, and the einsum's sum over k is taken as numpy's einsum does
        it there, from k = 0 up (a reduction over the slowest axis adds its slices in order;
        `tests/test_truth_propagator.py` compares the two bit for bit)."""
        t = np.asarray(t_s, dtype=np.float64)[:, None]
        t_list = t[:, 0].tolist()
        if not (self.start_s <= min(t_list) and max(t_list) <= self.end_s):
            return None
        dt = t - self._init                                 # (n, nseg)
        s = np.floor(dt / self._intlen)
        idx = s.astype(np.int64)
        np.minimum(idx, self._nrec_m1, out=idx)
        s = (dt - idx * self._intlen) * 2.0 / self._intlen - 1.0
        T = np.empty((self._kmax,) + s.shape)               # T_k(s), (kmax, n, nseg)
        T[0] = 1.0
        T[1] = s
        s2 = 2.0 * s
        for k in range(2, self._kmax):
            np.multiply(s2, T[k - 1], out=T[k])
            T[k] -= T[k - 2]
        coef = np.take(self._coef_k, self._offset + idx, axis=1)   # (kmax, n, nseg, 3)
        coef *= T[..., None]
        seg_pos = np.add.reduce(coef, axis=0)               # (n, nseg, 3)
        out = np.take(seg_pos, self._first_seg, axis=1, out=np.empty(
            (len(t), len(self.bodies), 3)))
        out[:, self._two_seg_bodies] += seg_pos[:, self._second_seg]
        return out

    def posvel_into(self, t_s: float, r_out, v_out) -> int:
        """Positions (m) and velocities (m/s) of ``bodies`` at TDB ``t_s``; 0 = OK."""
        if self.positions_into(t_s, r_out) != 0:
            return 1
        idx, s = self._locate(t_s)
        T, dT = self._T, self._dT
        dT[0] = 0.0
        dT[1] = 1.0
        for k in range(2, self._kmax):
            dT[k] = 2.0 * T[k - 1] + 2.0 * s * dT[k - 1] - dT[k - 2]
        c = self._coef[self._offset + idx]
        seg_v = np.einsum("sck,ks->sc", c, dT) * (2.0 / self._intlen)[:, None]
        np.dot(self._chain, seg_v, out=v_out)
        return 0

    def positions(self, t_s):
        """Vectorised (allocating) positions: shape t.shape + (n_bodies, 3)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        out = np.empty(t.shape + (len(self.bodies), 3))
        for i, ti in np.ndenumerate(t):
            if self.positions_into(float(ti), out[i]) != 0:
                raise ValueError(f"epoch {ti} s TDB outside DE421 ({self.start_s}..{self.end_s})")
        return out.reshape(np.shape(t_s) + (len(self.bodies), 3))


def de421_position_m(body: str, t_s, de421: DE421 | None = None):
    """SSB position (m) of `body` at TDB s since J2000 (array), shape t.shape + (3,): the very
    doubles of ``DE421.posvel(body, t_s)[0]`` without its velocity (jplephem's `compute` is the
    first half of its `compute_and_differentiate`; the chain summed in the same order). The
    photon generator asks for the Sun and Jupiter at each dwell's nodes: jplephem's operations,
    with its coefficients gathered from a contiguous copy (`sim.truth.spk_positions`)."""
    de = de421 if de421 is not None else default_de421()
    jd1, jd2 = _as_jd(t_s)
    de._check(jd1, jd2)
    shape = np.shape(jd1)
    jd1, jd2 = np.reshape(jd1, -1), np.reshape(jd2, -1)
    r = 0.0
    for center, target in BODY_CHAINS[body]:
        r = r + segment_position_km(de._kernel[center, target], jd1, jd2)
    return (r * 1e3).reshape(shape + (3,))


@functools.cache
def default_positions() -> DE421Positions:
    """A shared :class:`DE421Positions` (built once per process)."""
    return DE421Positions()


# ---- force model -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Manoeuvre:
    """Impulsive velocity change ``dv_mps`` (ICRF, m/s) at TDB ``t_s``."""
    t_s: float
    dv_mps: tuple


@dataclass(frozen=True)
class TruthForceModel:
    """The real forces on the craft (unknown to the flight software).

    ``cr`` differs on purpose from the onboard a-priori (``flightnav`` default 1.2).
    Gauss-Markov acceleration: each axis ``a(t)`` first-order with time constant ``gm_tau_s`` and
    steady-state sigma ``gm_sigma_mps2``, sampled exactly on a grid of ``gm_grid_s`` (default
    ``min(gm_tau_s / 8, 3 h)``) from ``numpy.random.default_rng(gm_seed)`` and joined by a cubic
    spline: a C2 forcing lets DOP853 keep long steps (a piecewise-linear one, with a kink every
    node, cost it three times more steps over a cruise at rtol 1e-12).
    """
    cr: float = 1.3
    area_to_mass_m2kg: float = 0.01
    srp: bool = True
    relativity: bool = True
    bodies: tuple = GRAVITY_BODIES
    constant_accel_mps2: tuple = (0.0, 0.0, 0.0)
    gm_sigma_mps2: float = 0.0
    gm_tau_s: float = 86_400.0
    gm_grid_s: float | None = None
    gm_seed: int = 0
    manoeuvres: tuple = field(default_factory=tuple)


class _GaussMarkovPath:
    """A seeded sample path of a 3-axis first-order Gauss-Markov acceleration on a grid."""

    def __init__(self, t0_s, t1_s, sigma, tau_s, grid_s, seed):
        n = int(np.ceil((t1_s - t0_s) / grid_s)) + 2
        self.t = t0_s + grid_s * np.arange(n)
        rng = np.random.default_rng(seed)
        phi = np.exp(-grid_s / tau_s)
        w = rng.standard_normal((n, 3))
        a = np.empty((n, 3))
        a[0] = sigma * w[0]
        q = sigma * np.sqrt(1.0 - phi * phi)
        for k in range(1, n):
            a[k] = phi * a[k - 1] + q * w[k]
        self.a = a

        # lazy: scipy.interpolate ~0.4 s; only the unmodelled-acceleration path
        from scipy.interpolate import CubicSpline

        self._spline = CubicSpline(self.t, self.a, axis=0)
        # the scalar path of the right-hand side (`at`): the spline's own piecewise cubics
        c = self._spline.c                                  # (4, n - 1, 3), highest power first
        self._knots = self._spline.x.tolist()
        self._cubics = [tuple(c[:, i, j].tolist() for j in range(3)) for i in range(c.shape[1])]

    def __call__(self, t_s):
        return self._spline(t_s)

    def at(self, t_s: float) -> np.ndarray:
        """The path at one epoch, (3,): the same doubles as ``self(t_s)``, without the array
        machinery of a scipy call (the right-hand sides no step announced ask for it here).

        scipy's PPoly evaluation (`scipy.interpolate._ppoly.evaluate`, no derivative) finds the
        interval i with x[i] <= t < x[i + 1] (the last one at the right end, the first or last
        one outside) and sums, from the constant term up, c[3 - k] * s**k * 1.0 with s = t - x[i]
        and s**k by repeated multiplication; the sum below does the same operations in the same
        order (`tests/test_truth_propagator.py` compares it bit for bit with the spline)."""
        return np.array(self.at_floats(t_s))

    def at_floats(self, t_s: float) -> tuple:
        """`at` as a tuple of 3 Python floats (the same doubles)."""
        knots = self._knots
        i = bisect_right(knots, t_s) - 1
        if i < 0:
            i = 0
        elif i > len(self._cubics) - 1:
            i = len(self._cubics) - 1
        s = t_s - knots[i]
        s2 = s * s
        s3 = s2 * s
        return tuple([(((0.0 + c0) + c1 * s) + c2 * s2) + c3 * s3
                      for c3, c2, c1, c0 in self._cubics[i]])

    def at_many(self, t_s) -> np.ndarray:
        """`at` at many epochs, (n, 3): the same operations elementwise, so the same doubles."""
        t = np.asarray(t_s, dtype=np.float64)
        c = self._spline.c                                  # (4, n_knots - 1, 3)
        i = np.clip(np.searchsorted(self._spline.x, t, side="right") - 1, 0, c.shape[1] - 1)
        s = (t - self._spline.x[i])[:, None]
        s2 = s * s
        s3 = s2 * s
        return (((0.0 + c[3, i]) + c[2, i] * s) + c[1, i] * s2) + c[0, i] * s3


class CollisionError(InputError):
    """The truth's trajectory from the state the user gave enters the Sun or a planet."""


class TruthDynamics:
    """Right-hand side of the truth ODE, state ``[r(3), v(3), TDB - tau]``, time from ``t_ref_s``."""

    def __init__(self, force: TruthForceModel, ephemeris=None, t_ref_s: float = 0.0,
                 gm_path: _GaussMarkovPath | None = None):
        self.force = force
        self.eph = ephemeris if ephemeris is not None else default_positions()
        names = tuple(self.eph.bodies)
        self.gm_all = np.asarray(self.eph.gm_m3s2, dtype=float)
        self.gm = np.array([g if b in force.bodies else 0.0 for b, g in zip(names, self.gm_all)])
        self.isun = names.index("sun")
        self.mu_sun = float(self.gm_all[self.isun])
        self.k_srp = force.cr * SRP_PRESSURE_1AU_NM2 * force.area_to_mass_m2kg * AU_M**2
        self.a_const = np.asarray(force.constant_accel_mps2, dtype=float)
        self._a_const = tuple(self.a_const.tolist())
        self.gm_path = gm_path
        self.t_ref_s = float(t_ref_s)
        self._P = np.zeros((len(names), 3))
        self.n_calls = 0
        # a state inside a body ends the integration (a collision course, e.g. a static start
        # at the SSB falls into the Sun: minutes of ever smaller steps, then nonsense, before)
        self.radii_m = np.array([BODY_RADII_KM.get(b, 0.0) * 1e3 for b in names])
        self.names = names
        n = len(names)
        self._d = np.empty((n, 3))
        self._d2, self._dn, self._g = np.empty(n), np.empty(n), np.empty(n)
        self._inside = np.empty(n, dtype=bool)
        # the time-only terms at the epochs the solver announced for its next step
        self._ahead = {}                # relative epoch -> row of the arrays below
        self._P_ahead = self._gm_ahead = None

    def announce(self, taus) -> None:
        """The solver's next right-hand sides come at the relative epochs `taus`
        (`sim.truth.stage_epochs`): evaluate the bodies' positions and the unmodelled
        acceleration for all of them at once (one vectorised pass instead of one per stage).
        Epochs it cannot batch are left to the per-call path, which has the same doubles."""
        t_abs = self.t_ref_s + np.asarray(taus, dtype=np.float64)
        at = getattr(self.eph, "positions_at", None)
        P = at(t_abs) if at is not None else None
        if P is None:
            self._ahead = {}
            return
        self._P_ahead = P
        self._gm_ahead = (self.gm_path.at_many(t_abs).tolist() if self.gm_path is not None
                          else None)
        self._ahead = {tau: k for k, tau in enumerate(np.asarray(taus, dtype=np.float64).tolist())}

    def _accel_floats(self, t_s, r, v, ahead=None):
        """(a_x, a_y, a_z, dTDB/dtau - 1) as Python floats; `v` as 3 floats; `ahead`: the row
        of the announced epochs' positions and unmodelled acceleration at t_s (None: evaluate
        them here).

        The per-body arrays go through buffers made once (`_d`, ...) and the 3-vector sums are
        done on Python floats: the same IEEE operations, in the same order, as the allocating
        numpy expressions in the comments (elementwise +, -, *, / and pow round alike in
        numpy and Python, and negation is exact), so the same doubles. The per-body
        reductions (einsum, @) stay numpy's; its 3-element dot products (OpenBLAS's ddot) add
        the products from the first up without fused multiply-adds, as the Python sums here do
        (`tests/test_truth_propagator.py` holds the RHS to the allocating numpy expressions bit
        for bit)."""
        if ahead is not None:
            P = self._P_ahead[ahead]
        elif self.eph.positions_into(t_s, self._P) != 0:
            raise ValueError(f"truth: epoch {t_s} s TDB outside the ephemeris "
                             f"({self.eph.start_s}..{self.eph.end_s})")
        else:
            P = self._P
        d, d2, dn, g = self._d, self._d2, self._dn, self._g
        np.subtract(r, P, out=d)                            # d = r - P
        np.einsum("ij,ij->i", d, d, out=d2)
        np.sqrt(d2, out=dn)
        if np.count_nonzero(np.less(dn, self.radii_m, out=self._inside)):
            k = int(np.argmax(self.radii_m - dn))
            raise CollisionError(f"truth: the craft's trajectory enters the {self.names[k]} at "
                                 f"{(t_s - self.t_ref_s) / DAY_S:.3f} days into the arc "
                                 f"({dn[k] / 1e3:.0f} km from its centre, radius "
                                 f"{self.radii_m[k] / 1e3:g} km): the initial state leads into "
                                 "it (trajectory.position_au / velocity_kms)")
        np.multiply(d2, dn, out=g)                          # a = -(gm / (d2 dn)) @ d
        np.divide(self.gm, g, out=g)
        ax, ay, az = (g @ d).tolist()                       # (-g) @ d = -(g @ d), exactly
        ax, ay, az = -ax, -ay, -az
        sx, sy, sz = d[self.isun].tolist()
        rs = float(dn[self.isun])
        vx, vy, vz = v
        vv = (vx * vx + vy * vy) + vz * vz                  # v @ v
        if self.force.srp:                                  # a + (k_srp / rs^3) ds
            f = self.k_srp / rs**3
            ax, ay, az = ax + f * sx, ay + f * sy, az + f * sz
        if self.force.relativity:   # a + mu/(c^2 rs^3) ((4 mu/rs - v.v) ds + 4 (ds.v) v)
            mu = self.mu_sun
            f = mu / (_C2 * rs**3)
            p = 4.0 * mu / rs - vv
            q = 4.0 * ((sx * vx + sy * vy) + sz * vz)       # 4 (ds @ v)
            ax = ax + f * (p * sx + q * vx)
            ay = ay + f * (p * sy + q * vy)
            az = az + f * (p * sz + q * vz)
        cx, cy, cz = self._a_const
        ax, ay, az = ax + cx, ay + cy, az + cz
        if self.gm_path is not None:
            gx, gy, gz = (self._gm_ahead[ahead] if ahead is not None
                          else self.gm_path.at_floats(t_s))
            ax, ay, az = ax + gx, ay + gy, az + gz
        np.divide(1.0, dn, out=g)                           # w = (gm . (1 / dn) + v.v / 2) / c^2
        w = (float(self.gm_all @ g) + 0.5 * vv) / _C2
        return ax, ay, az, w - L_B - L_B * w

    def acceleration(self, t_s, r, v):
        """Total acceleration (m/s^2) and dTDB/dtau - 1 at absolute TDB ``t_s``."""
        ax, ay, az, rate_m1 = self._accel_floats(t_s, np.asarray(r, dtype=np.float64),
                                                 np.asarray(v, dtype=np.float64).tolist())
        return np.array([ax, ay, az]), rate_m1

    def __call__(self, tau, y):
        self.n_calls += 1
        rx, ry, rz, vx, vy, vz, _ = y.tolist()
        ax, ay, az, rate_m1 = self._accel_floats(self.t_ref_s + tau, y[0:3], (vx, vy, vz),
                                                 self._ahead.get(tau))
        return np.array([vx, vy, vz, ax, ay, az, rate_m1 / (1.0 + rate_m1)])   # d(TDB - tau)/dTDB


# ---- trajectory with vectorised dense output --------------------------------------------------

class _Segment:
    """One manoeuvre-free arc: the DOP853 dense output of every step, as power-basis polynomials.

    scipy's ``Dop853DenseOutput`` writes y(x) = y_old + F6 x (1-x) x (1-x) ... (alternating
    factors x and 1 - x, x the fraction of the step); the same polynomial is rewritten here once as
    ``sum_k c_k x^k`` so that many epochs in one step cost one Horner pass per component.
    """

    def __init__(self, sol, t_ref_s):
        self.t_ref_s = t_ref_s
        self.ts = np.asarray(sol.ts)                        # step boundaries (relative, increasing)
        self.t_old = np.array([ip.t_old for ip in sol.interpolants])
        self.h = np.array([ip.h for ip in sol.interpolants])
        F = np.array([ip.F for ip in sol.interpolants])     # (n_steps, n_terms, n_comp)
        n_steps, n_terms, n_comp = F.shape
        c = np.zeros((n_steps, n_terms + 1, n_comp))        # c[:, k] multiplies x**k
        for j in range(n_terms):
            c[:, 0] += F[:, n_terms - 1 - j]
            shifted = np.zeros_like(c)
            shifted[:, 1:] = c[:, :-1]
            c = shifted if j % 2 == 0 else c - shifted      # times x, or times (1 - x)
        c[:, 0] += np.array([ip.y_old for ip in sol.interpolants])
        self.c = c

    # epochs per block of `evaluate`: the gathered coefficients are block x (deg + 1) x n_cols
    BLOCK = 16384

    def _columns(self, cols) -> np.ndarray:
        """The coefficients of components `cols` only, (n_steps, deg + 1, n_cols), kept."""
        key = tuple(cols)
        cache = self.__dict__.setdefault("_cols", {})
        if key not in cache:
            cache[key] = np.ascontiguousarray(self.c[:, :, list(key)])
        return cache[key]

    def evaluate(self, tau, cols, derivative=False):
        """Components ``cols`` (and their d/dt) at relative times ``tau`` (1-d) in this arc.

        One Horner pass over all the epochs and columns of a block at once, each epoch with its
        own step's coefficients (gathered): per element the same operations as one pass per step
        and column, so the same doubles, in any epoch order, without a loop over the steps."""
        i = np.clip(np.searchsorted(self.ts, tau, side="right") - 1, 0, len(self.h) - 1)
        y = np.empty((tau.size, len(cols)))
        dy = np.empty_like(y) if derivative else None
        deg = self.c.shape[1] - 1
        cols = list(cols)
        for a in range(0, tau.size, self.BLOCK):
            ib = i[a:a + self.BLOCK]
            hb = self.h[ib][:, None]
            x = (tau[a:a + self.BLOCK] - self.t_old[ib])[:, None] / hb
            ck = self._columns(cols)[ib]                    # (block, deg + 1, n_cols)
            acc = ck[:, deg].copy()
            for p in range(deg - 1, -1, -1):
                acc *= x
                acc += ck[:, p]
            y[a:a + self.BLOCK] = acc
            if derivative:
                acc = deg * ck[:, deg]
                for p in range(deg - 1, 0, -1):
                    acc *= x
                    acc += p * ck[:, p]
                dy[a:a + self.BLOCK] = acc / hb
        return y, dy


class TruthTrajectory:
    """Truth trajectory from :func:`propagate_truth` (``sim.truth.kinematics.Trajectory`` protocol)."""

    def __init__(self, t_start_s, t_end_s, segments, seg_starts, n_rhs_calls, force):
        self.t_start_s = float(t_start_s)
        self.t_end_s = float(t_end_s)
        self._segments = segments
        self._seg_starts = np.asarray(seg_starts, dtype=float)   # absolute TDB s
        self.n_rhs_calls = n_rhs_calls
        self.force = force

    def _eval(self, t_s, cols, derivative=False):
        t = np.asarray(t_s, dtype=np.float64)
        flat = t.reshape(-1)
        if not np.all(np.isfinite(flat)):
            raise ValueError("truth trajectory: non-finite epoch")
        if flat.size and (np.min(flat) < self.t_start_s - 1e-6 or np.max(flat) > self.t_end_s + 1e-6):
            raise ValueError(f"truth trajectory: epoch(s) {np.min(flat)}..{np.max(flat)} s TDB "
                             f"outside {self.t_start_s}..{self.t_end_s}")
        y = np.empty((flat.size, len(cols)))
        dy = np.empty_like(y) if derivative else None
        k = np.clip(np.searchsorted(self._seg_starts, flat, side="right") - 1, 0,
                    len(self._segments) - 1)
        if len(self._segments) == 1:
            seg = self._segments[0]
            y, dy = seg.evaluate(flat - seg.t_ref_s, cols, derivative)
        else:
            for j in np.unique(k):
                sel = k == j
                seg = self._segments[j]
                yj, dj = seg.evaluate(flat[sel] - seg.t_ref_s, cols, derivative)
                y[sel] = yj
                if derivative:
                    dy[sel] = dj
        return t.shape, y, dy

    def state(self, t_s):
        """SSB position (m) and velocity (m/s) at TDB ``t_s`` (float s since J2000), shape (..., 3).

        At a manoeuvre epoch the post-manoeuvre state is returned.
        """
        shape, y, _ = self._eval(t_s, (0, 1, 2, 3, 4, 5))
        return y[:, 0:3].reshape(shape + (3,)), y[:, 3:6].reshape(shape + (3,))

    def position(self, t_s):
        """SSB position (m) only, shape (..., 3)."""
        shape, y, _ = self._eval(t_s, (0, 1, 2))
        return y.reshape(shape + (3,))

    def acceleration_mps2(self, t_s):
        """Acceleration from the dense output's derivative (for checks), shape (..., 3)."""
        shape, _, dy = self._eval(t_s, (3, 4, 5), derivative=True)
        return dy.reshape(shape + (3,))

    def tdb_minus_tau_s(self, t_s):
        """(TDB - t_start) - (tau - tau_start) in seconds at TDB ``t_s``."""
        shape, y, _ = self._eval(t_s, (6,))
        return y[:, 0].reshape(shape)


def gauss_markov_path(force: TruthForceModel, t0_s: float, t1_s: float):
    """The seeded Gauss-Markov acceleration path of ``force`` on [t0_s, t1_s] (None if off)."""
    if not force.gm_sigma_mps2 > 0.0:
        return None
    grid = force.gm_grid_s if force.gm_grid_s is not None else min(force.gm_tau_s / 8, 10_800.0)
    return _GaussMarkovPath(t0_s, t1_s, force.gm_sigma_mps2, force.gm_tau_s, grid, force.gm_seed)


def propagate_truth(r0_m, v0_mps, t0_s: float, t1_s: float, force: TruthForceModel | None = None,
                    ephemeris=None, rtol: float = 1e-12, atol_m: float = 1e-4,
                    atol_mps: float = 1e-10, atol_s: float = 1e-15,
                    gm_path=None) -> TruthTrajectory:
    """Integrate the truth from ``(r0, v0)`` at TDB ``t0_s`` to ``t1_s`` (> t0_s).

    Parameters
    ----------
    r0_m, v0_mps : array (3,)
        SSB position and velocity at ``t0_s`` (before any manoeuvre scheduled exactly at t0).
    force : TruthForceModel
        Real force settings; manoeuvres outside (t0, t1] are an error.
    ephemeris
        Positions source with the onboard interface (default: the full DE421 kernel).
    rtol, atol_m, atol_mps, atol_s
        DOP853 tolerances (rtol at most 1e-12 for the truth).
    gm_path
        The Gauss-Markov acceleration path to use (`gauss_markov_path`; default: drawn from
        ``force``'s seed on [t0, t1]). A run re-propagated from a manoeuvre passes its own path
        so that the truth's unmodelled acceleration does not change at the burn.

    Returns
    -------
    TruthTrajectory
    """
    # lazy: scipy.integrate ~0.4 s; static and OEM truths never integrate
    from scipy.integrate import solve_ivp

    from sim.truth.stage_epochs import MATCHES_SCIPY, StageEpochDOP853

    force = force if force is not None else TruthForceModel()
    if not (np.isfinite(t0_s) and np.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"propagate_truth: need finite t0 < t1, got {t0_s}, {t1_s}")
    y = np.concatenate([np.asarray(r0_m, float), np.asarray(v0_mps, float), [0.0]])
    if y.shape != (7,) or not np.all(np.isfinite(y)):
        raise ValueError("propagate_truth: initial state must be 6 finite numbers")
    mans = sorted(force.manoeuvres, key=lambda m: m.t_s)
    for m in mans:
        if not (t0_s <= m.t_s < t1_s):
            raise ValueError(f"manoeuvre at {m.t_s} s TDB outside the arc {t0_s}..{t1_s}")
    if gm_path is None:
        gm_path = gauss_markov_path(force, t0_s, t1_s)
    atol = np.array([atol_m] * 3 + [atol_mps] * 3 + [atol_s])
    edges = [t0_s] + [m.t_s for m in mans] + [t1_s]
    segments, starts = [], []
    calls = 0
    for k in range(len(edges) - 1):
        if k > 0:
            y = y.copy()
            y[3:6] += np.asarray(mans[k - 1].dv_mps, float)
        a, b = edges[k], edges[k + 1]
        if b <= a:
            continue
        rhs = TruthDynamics(force, ephemeris, t_ref_s=a, gm_path=gm_path)
        if MATCHES_SCIPY:
            sol = solve_ivp(rhs, (0.0, b - a), y, method=StageEpochDOP853, rtol=rtol,
                            atol=atol, dense_output=True, announce=rhs.announce)
        else:
            sol = solve_ivp(rhs, (0.0, b - a), y, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True)
        if not sol.success:
            raise RuntimeError(f"truth integration failed on {a}..{b}: {sol.message}")
        calls += rhs.n_calls
        segments.append(_Segment(sol.sol, a))
        starts.append(a)
        y = sol.y[:, -1]
    return TruthTrajectory(t0_s, t1_s, segments, starts, calls, force)
