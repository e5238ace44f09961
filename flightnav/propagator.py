"""Onboard fixed-step propagator: state, state-transition matrix and TDB - tau.

API (used by the EKF)
---------------------
``prop = FixedStepPropagator(dynamics, step_s=..., method="picard", estimate_srp_scale=False)``

``status, x_new, phi, dtdb_minus_tau_s = prop.propagate(x, t0_s, dt_s, with_stm=True, n_steps=None)``

* ``x``: ``[r(3) m, v(3) m/s]``, or ``[r, v, k]`` when ``estimate_srp_scale`` (state size
  ``prop.n``): ``k`` scales the dynamics' nominal SRP, i.e. the effective Cr is ``k * dynamics.cr``
  (build the dynamics with ``cr=1`` to make the 7th state Cr itself).
* ``t0_s``: TDB seconds since J2000 (float); ``dt_s`` may be negative (backward propagation).
* steps: with ``n_steps=None`` the configured ``step_s`` must divide ``dt_s`` (to 1e-9 relative);
  otherwise the call returns ``PropagationStatus.STEP_DOES_NOT_DIVIDE`` and leaves the outputs
  untouched.
  Pass ``n_steps=prop.n_steps_for(dt_s)`` to split any interval into equal steps no longer than
  ``step_s`` instead: the step is then ``dt_s / n_steps``, stated, never a silent remainder.
* ``x_new`` (n,), ``phi`` (n, n) (identity when ``with_stm`` is False) are the propagator's own
  output buffers, overwritten by the next call (pass ``x_out=``/``phi_out=`` to use yours).
* ``dtdb_minus_tau_s``: increment of TDB - tau over the interval (s), integrated along the
  propagated trajectory from ``dTDB/dtau - 1`` (docs/physics.md section 2).
* ``status`` (a :class:`PropagationStatus`, an ``int``): ``OK`` 0, ``NONFINITE_STATE`` 1 (input
  or a step produced NaN/inf), ``EPHEMERIS_WINDOW`` 2 (an epoch of the interval lies outside the
  onboard ephemeris), ``STEP_DOES_NOT_DIVIDE`` 3, ``TOO_MANY_STEPS`` 4 (more than ``max_steps``),
  ``BAD_ARGUMENT`` 5 (wrong state size, non-finite epoch or interval, n_steps < 1),
  ``NOT_CONVERGED`` 6 (Picard iteration limit reached), ``INSIDE_BODY`` 7 (a stage or node point
  closer to a body's centre than its radius: point-mass gravity has no meaning there). On any
  nonzero status the outputs hold the input state and identity (never a half-propagated answer).

Configuration errors (step not positive, unknown method) raise ``ValueError`` at construction.
Process noise for the same interval: :mod:`flightnav.process_noise`.

Method and step (measured: ``python benchmarks/propagation.py --table``)
-----------------------------------------------------------------------
Default: modified Chebyshev-Picard iteration (MCPI; Bai & Junkins 2011) on fixed segments. Each
segment of length h carries the trajectory as a Chebyshev polynomial of degree N on N+1
Chebyshev-Gauss-Lobatto nodes; Picard iteration ``v <- v0 + int a(r, v)``, ``r <- r0 + int v``
(the integral is one precomputed (N+1)x(N+1) matrix) converges to the collocation solution in
4-9 passes. Fixed nodes mean the ephemeris is read once per node per segment and every pass
evaluates all node forces in one vectorised numpy call. The STM follows by the same iteration on
the (linear) variational equations ``Phi'' = G Phi + G_v Phi'``, with the partials at the
converged nodes; ``TDB - tau`` by quadrature of the proper-time rate at the nodes. N comes from
the segment length (``NODE_RULE``): 8 up to a day, 16 to 5 days, 24 to 10, 32 to 20, 48 to 40.
``method="rk8"`` (12-stage 8th-order Dormand-Prince tableau of DOP853, without its step control;
STM through the variational equations at the state's own stages) and ``"rk4"`` remain available.

Position error after 30 days from the 2026 cruise's Earth-SOI exit, against the truth propagator
(sim.truth.dynamics, DOP853 rtol 1e-13) with the same forces and ephemeris, and wall time for the 30 days
with STM (2-core machine shared with other jobs, so times are +-50 %):

======  ========  =====  =================  ===============
method  step      N      30-day error (m)   time w/ STM (s)
======  ========  =====  =================  ===============
rk4     1 h       -      0.072              0.53
rk4     3 h       -      6.2                0.18
rk8     12 h      -      0.0023             0.13
rk8     1 day     -      1.05               0.077
rk8     2 days    -      141                0.029
picard  1 h       8      0.0046             0.81
picard  1 day     8      0.0047             0.035
picard  10 days   16     0.22               0.0066
picard  10 days   24     0.0047             0.0057
picard  20 days   32     0.0045             0.0025
picard  30 days   32     0.017              0.0012
picard  30 days   48     0.0046             0.0018
======  ========  =====  =================  ===============

Errors of 2-5 mm are the floor of the comparison (the two codes and double precision at
1.5e11 m). Default: Picard, 30-day segments (``DEFAULT_STEP_S``) with the rule's degree 48 for
long arcs: the whole 287-day cruise with STM in about 0.02-0.05 s, 0.14 m from the truth. For
the EKF's 1-14 h intervals use ``n_steps=prop.n_steps_for(dt_s)``: one segment of degree 8,
about 0.4-0.5 ms with STM, at the same floor. Picard needs the craft outside planetary spheres of
influence (or short segments near a planet): a segment whose iteration does not converge
returns ``NOT_CONVERGED``, never an unconverged state.
"""

from __future__ import annotations

import numpy as np

from flightnav.dynamics import NodeDynamics
from flightnav.rk_tableaus import tableau as _tableau
from flightnav.status import DynamicsStatus, PropagationStatus

DEFAULT_METHOD = "picard"
DEFAULT_STEP_S = 30 * 86_400.0
# Chebyshev degree per Picard segment, by segment length (measured, see the module docstring):
# (longest segment in days, degree). Longer segments than the last entry are refused.
NODE_RULE = ((1.0, 8), (5.0, 16), (10.0, 24), (20.0, 32), (40.0, 48))
MAX_PICARD_STEP_S = NODE_RULE[-1][0] * 86_400.0
DEFAULT_MAX_STEPS = 200_000
DEFAULT_MAX_ITER = 40


def chebyshev_picard_matrices(n: int):
    """Chebyshev-Gauss-Lobatto nodes on [-1, 1] (increasing) and the integration matrix S.

    ``(S @ f)[j]`` is the integral from -1 to node j of the degree-n Chebyshev interpolant of the
    values ``f`` at the nodes (exact for polynomials of degree <= n).
    """
    from numpy.polynomial import chebyshev as C

    tau = -np.cos(np.pi * np.arange(n + 1) / n)
    V = C.chebvander(tau, n)                          # V[j, k] = T_k(tau_j)
    Vinv = np.linalg.inv(V)                           # construction time only
    S = np.empty((n + 1, n + 1))
    for i in range(n + 1):
        coef = C.chebint(Vinv[:, i], lbnd=-1.0)
        S[:, i] = C.chebval(tau, coef)
    return tau, S


class FixedStepPropagator:
    """Fixed-step propagation of ``[r, v(, k_srp)]``, its STM and ``TDB - tau``.

    Parameters
    ----------
    dynamics : flightnav.dynamics.Dynamics
        Force model (with its ephemeris).
    step_s : float
        Step (s): the RK step, or the Picard segment length.
    method : {"picard", "rk8", "rk4"}
        Integrator (see the module docstring).
    estimate_srp_scale : bool
        State has a 7th component scaling the nominal SRP (constant, with its STM column).
    nodes : int, optional
        Picard: Chebyshev degree per segment (degree + 1 force evaluations per iteration); by
        default chosen from the segment length by ``NODE_RULE``.
    max_iter : int
        Picard: iteration limit per segment (``NOT_CONVERGED`` beyond it).
    tol_m, tol_mps : float
        Picard: convergence when successive iterates differ by at most these at every node.
    max_steps : int
        Upper bound on steps in one call (bounded loop).
    """

    def __init__(self, dynamics, step_s: float = DEFAULT_STEP_S, method: str = DEFAULT_METHOD,
                 estimate_srp_scale: bool = False, nodes: int | None = None,
                 max_iter: int = DEFAULT_MAX_ITER, tol_m: float = 1e-3, tol_mps: float = 1e-10,
                 max_steps: int = DEFAULT_MAX_STEPS):
        if not (np.isfinite(step_s) and step_s > 0.0):
            raise ValueError(f"FixedStepPropagator: step_s must be finite and > 0, got {step_s}")
        if int(max_steps) < 1:
            raise ValueError(f"FixedStepPropagator: max_steps must be >= 1, got {max_steps}")
        if method == "picard":
            if nodes is not None and not (4 <= int(nodes) <= 128):
                raise ValueError(f"FixedStepPropagator: nodes must be in 4..128, got {nodes}")
            if nodes is None and step_s > MAX_PICARD_STEP_S * (1 + 1e-12):
                raise ValueError(f"FixedStepPropagator: Picard step {step_s / 86_400.0:g} d longer than "
                                 f"{NODE_RULE[-1][0]:g} d (give nodes= explicitly)")
            if int(max_iter) < 2:
                raise ValueError(f"FixedStepPropagator: max_iter must be >= 2, got {max_iter}")
        else:
            _tableau(method)
        self.dynamics = dynamics
        self.step_s = float(step_s)
        self.method = method
        self.estimate_srp_scale = bool(estimate_srp_scale)
        self.max_steps = int(max_steps)
        n = 7 if self.estimate_srp_scale else 6
        self.n = n
        self.x_out = np.zeros(n)
        self.phi_out = np.eye(n)
        self._eye = np.eye(n)
        self.n_evaluations = 0
        self._a = np.zeros(3)
        self._dadr = np.zeros((3, 3))
        self._dadv = np.zeros((3, 3))
        self._dadcr = np.zeros(3)
        if method == "picard":
            self._init_picard(None if nodes is None else int(nodes), int(max_iter), float(tol_m),
                              float(tol_mps))
        else:
            self._A, self._B, self._C = _tableau(method)
            self.n_stages = len(self._B)
            m = n + n * n + 1          # state, STM, TDB - tau
            self._m_full = m
            self._y = np.zeros(m)
            self._ys = np.zeros(m)
            self._K = np.zeros((self.n_stages, m))

    # -- helpers -----------------------------------------------------------------------------------
    def n_steps_for(self, dt_s: float) -> int:
        """Fewest equal steps no longer than ``step_s`` covering ``dt_s`` (at least 1)."""
        if not np.isfinite(dt_s):
            return 1
        return max(1, int(np.ceil(abs(dt_s) / self.step_s * (1.0 - 1e-12))))

    def _cr_eff(self, x):
        return self.dynamics.cr * (x[6] if self.estimate_srp_scale else 1.0)

    # -- the call ----------------------------------------------------------------------------------
    def propagate(self, x, t0_s: float, dt_s: float, with_stm: bool = True, n_steps=None,
                  x_out=None, phi_out=None):
        """Propagate ``x`` from TDB ``t0_s`` over ``dt_s``; see the module docstring.

        Returns
        -------
        status : PropagationStatus
        x_new : ndarray (n,)
        phi : ndarray (n, n)
        dtdb_minus_tau_s : float
        """
        n = self.n
        xo = self.x_out if x_out is None else x_out
        po = self.phi_out if phi_out is None else phi_out
        x = np.asarray(x, dtype=np.float64)

        def fail(status):
            if x.shape == (n,):
                xo[...] = x
            po[...] = self._eye
            return PropagationStatus(status), xo, po, 0.0

        if x.shape != (n,):
            return fail(PropagationStatus.BAD_ARGUMENT)
        if not np.all(np.isfinite(x)):
            return fail(PropagationStatus.NONFINITE_STATE)
        if not (np.isfinite(t0_s) and np.isfinite(dt_s)):
            return fail(PropagationStatus.BAD_ARGUMENT)
        if n_steps is None:
            k = round(abs(dt_s) / self.step_s)
            if abs(k * self.step_s - abs(dt_s)) > 1e-9 * max(1.0, abs(dt_s)):
                return fail(PropagationStatus.STEP_DOES_NOT_DIVIDE)
            n_steps = k
        else:
            n_steps = int(n_steps)
            if n_steps < 1:
                return fail(PropagationStatus.BAD_ARGUMENT)
        if n_steps > self.max_steps:
            return fail(PropagationStatus.TOO_MANY_STEPS)
        dyn = self.dynamics
        t1_s = t0_s + dt_s
        if min(t0_s, t1_s) < dyn.start_s or max(t0_s, t1_s) > dyn.end_s:
            return fail(PropagationStatus.EPHEMERIS_WINDOW)
        if n_steps == 0:                    # dt_s == 0
            xo[...] = x
            po[...] = self._eye
            return PropagationStatus.OK, xo, po, 0.0
        if self.method == "picard":
            status, dtau = self._run_picard(x, t0_s, dt_s / n_steps, n_steps, with_stm, xo, po)
        else:
            status, dtau = self._run_rk(x, t0_s, dt_s / n_steps, n_steps, with_stm, xo, po)
        if status != PropagationStatus.OK:
            return fail(status)
        return PropagationStatus.OK, xo, po, dtau

    # -- Runge-Kutta -------------------------------------------------------------------------------
    def _rhs(self, t_s, y, out, with_stm):
        n = self.n
        dyn = self.dynamics
        k_srp = y[6] if self.estimate_srp_scale else 1.0
        want_v = with_stm and dyn.relativity
        status, rate = dyn.evaluate(
            t_s, y[0:3], y[3:6], dyn.cr * k_srp, self._a,
            self._dadr if with_stm else None,
            self._dadv if want_v else None,
            self._dadcr if (with_stm and self.estimate_srp_scale) else None,
            want_potential=True)
        self.n_evaluations += 1
        if status != 0:
            return status
        out[0:3] = y[3:6]
        out[3:6] = self._a
        if self.estimate_srp_scale:
            out[6] = 0.0
        if with_stm:
            phi = y[n:n + n * n].reshape(n, n)
            dphi = out[n:n + n * n].reshape(n, n)
            dphi[0:3] = phi[3:6]
            np.dot(self._dadr, phi[0:3], out=dphi[3:6])
            if want_v:
                dphi[3:6] += self._dadv @ phi[3:6]
            if self.estimate_srp_scale:
                dphi[3:6] += np.outer(dyn.cr * self._dadcr, phi[6])
                dphi[6] = 0.0
        out[-1] = rate / (1.0 + rate)
        return 0

    def _run_rk(self, x, t0_s, h, n_steps, with_stm, xo, po):
        n = self.n
        m = self._m_full if with_stm else n + 1
        y = self._y[:m]
        ys = self._ys[:m]
        K = self._K[:, :m]
        y[0:n] = x
        if with_stm:
            y[n:n + n * n] = self._eye.reshape(-1)
        y[m - 1] = 0.0
        A, B, C = self._A, self._B, self._C
        ns = self.n_stages
        for step in range(n_steps):
            t = t0_s + step * h
            for s in range(ns):
                if s == 0:
                    ys[...] = y
                else:
                    np.dot(A[s, :s], K[:s], out=ys)
                    ys *= h
                    ys += y
                st = self._rhs(t + C[s] * h, ys, K[s], with_stm)
                if st != 0:
                    return (PropagationStatus.INSIDE_BODY if st == DynamicsStatus.INSIDE_BODY
                            else PropagationStatus.EPHEMERIS_WINDOW), 0.0
            np.dot(B, K, out=ys)
            ys *= h
            y += ys
            if not np.all(np.isfinite(y[0:n])):
                return PropagationStatus.NONFINITE_STATE, 0.0
        xo[...] = y[0:n]
        if with_stm:
            po[...] = y[n:n + n * n].reshape(n, n)
        else:
            po[...] = self._eye
        return PropagationStatus.OK, float(y[m - 1])

    # -- Chebyshev-Picard (MCPI) ------------------------------------------------------------------
    def _init_picard(self, nodes, max_iter, tol_m, tol_mps):
        self.nodes = nodes
        self.max_iter = max_iter
        self.tol_m = tol_m
        self.tol_mps = tol_mps
        degrees = (nodes,) if nodes is not None else tuple(k for _, k in NODE_RULE)
        self._cheb = {}
        for k in degrees:
            tau, S = chebyshev_picard_matrices(k)
            self._cheb[k] = (0.5 * (tau + 1.0), S)        # node fractions 0..1, integration matrix
        M = max(degrees) + 1
        n = self.n
        self._nd = NodeDynamics(self.dynamics, M)
        self._tn = np.zeros(M)
        self._R = np.zeros((M, 3))
        self._V = np.zeros((M, 3))
        self._Rn = np.zeros((M, 3))
        self._Vn = np.zeros((M, 3))
        self._An = np.zeros((M, 3))
        self._G = np.zeros((M, 3, 3))
        self._Gv = np.zeros((M, 3, 3))
        self._acr = np.zeros((M, 3))
        self._PR = np.zeros((M, 3, n))
        self._PV = np.zeros((M, 3, n))
        self._PRn = np.zeros((M, 3, n))
        self._PVn = np.zeros((M, 3, n))
        self._Pacc = np.zeros((M, 3, n))
        self._rate = np.zeros(M)
        self._phi = np.zeros((n, n))
        self._dt = np.zeros(M)
        self.last_iterations = 0
        self.last_degree = 0
        self.last_nodes = None          # (fractions, R, V, rate) of the last Picard segment
        self.last_stm_nodes = None      # (PR, PV): its STM rows at the nodes

    def degree_for(self, h_s: float) -> int:
        """Chebyshev degree used for a Picard segment of length ``|h_s|``."""
        if self.nodes is not None:
            return self.nodes
        days = abs(h_s) / 86_400.0
        for limit, k in NODE_RULE:
            if days <= limit * (1.0 + 1e-12):
                return k
        return NODE_RULE[-1][1]

    def _run_picard(self, x, t0_s, h, n_steps, with_stm, xo, po):
        n = self.n
        nd = self._nd
        deg = self.degree_for(h)
        if abs(h) > MAX_PICARD_STEP_S * (1 + 1e-12) and self.nodes is None:
            return PropagationStatus.BAD_ARGUMENT, 0.0
        frac, S = self._cheb[deg]
        M = deg + 1
        self.last_degree = deg
        h2 = 0.5 * h
        R, V, Rn, Vn = self._R[:M], self._V[:M], self._Rn[:M], self._Vn[:M]
        A = self._An[:M]
        tn = self._tn[:M]
        r = x[0:3].copy()
        v = x[3:6].copy()
        cr = self._cr_eff(x)
        phi = self._phi
        phi[...] = self._eye
        dtau = 0.0
        dt = self._dt[:M]
        np.multiply(frac, h, out=dt)
        iters_max = 0
        for step in range(n_steps):
            t_a = t0_s + step * h
            np.add(t_a, dt, out=tn)
            if nd.load_nodes(tn) != 0:
                return PropagationStatus.EPHEMERIS_WINDOW, 0.0
            # warm start: constant-acceleration arc from the segment start
            R[...] = r
            V[...] = v
            R += dt[:, None] * v
            converged = False
            for it in range(self.max_iter):
                if nd.accelerations(R, V, cr, A) != 0:
                    return PropagationStatus.INSIDE_BODY, 0.0
                self.n_evaluations += M
                np.dot(S, A, out=Vn)
                Vn *= h2
                Vn += v
                np.dot(S, Vn, out=Rn)
                Rn *= h2
                Rn += r
                # the arrays' own max (np.max's reduction without its wrapper: per iteration)
                dr = float(np.abs(Rn - R).max())
                dv = float(np.abs(Vn - V).max())
                R, Rn = Rn, R
                V, Vn = Vn, V
                if not (np.isfinite(dr) and np.isfinite(dv)):
                    return PropagationStatus.NONFINITE_STATE, 0.0
                if dr <= self.tol_m and dv <= self.tol_mps:
                    converged = True
                    break
            iters_max = max(iters_max, it + 1)
            if not converged:
                return PropagationStatus.NOT_CONVERGED, 0.0
            # geometry of the converged arc (one more force pass at the final iterate)
            if nd.accelerations(R, V, cr, A) != 0:
                return PropagationStatus.INSIDE_BODY, 0.0
            self.n_evaluations += M
            rate = self._rate[:M]
            nd.rate_minus_one(V, rate)
            rate /= 1.0 + rate
            dtau += h2 * float(S[-1] @ rate)
            if with_stm:
                st = self._picard_stm(R, V, cr, h2, phi, S, M)
                if st != PropagationStatus.OK:
                    return st, 0.0
            r[...] = R[-1]
            v[...] = V[-1]
        # the last segment's converged nodes, read by flightnav.grid_segment (dense output)
        self.last_nodes = (frac, R, V, self._rate[:M])
        self.last_iterations = iters_max
        xo[0:3] = r
        xo[3:6] = v
        if n == 7:
            xo[6] = x[6]
        po[...] = phi if with_stm else self._eye
        return PropagationStatus.OK, dtau

    def _picard_stm(self, R, V, cr, h2, phi, S, M):
        """Variational equations on the converged segment by Picard iteration (linear)."""
        nd = self._nd
        want_v = self.dynamics.relativity
        G, Gv, acr = self._G[:M], self._Gv[:M], self._acr[:M]
        nd.partials(R, V, cr, G, Gv if want_v else None, acr if self.estimate_srp_scale else None)
        PR, PV, PRn, PVn = self._PR[:M], self._PV[:M], self._PRn[:M], self._PVn[:M]
        Pacc = self._Pacc[:M]
        pr0 = phi[0:3]
        pv0 = phi[3:6]
        PR[...] = pr0
        PR += self._dt[:M, None, None] * pv0
        PV[...] = pv0
        scale_r = max(1.0, float(np.max(np.abs(pr0))), float(np.max(np.abs(pv0))) * abs(2 * h2))
        scale_v = max(1.0, float(np.max(np.abs(pv0))), float(np.max(np.abs(pr0))) / abs(2 * h2))
        for it in range(self.max_iter):
            np.matmul(G, PR, out=Pacc)
            if want_v:
                Pacc += Gv @ PV
            if self.estimate_srp_scale:
                Pacc[:, :, 6] += self.dynamics.cr * acr
            np.dot(S, Pacc.reshape(M, -1), out=PVn.reshape(M, -1))
            PVn *= h2
            PVn += pv0
            np.dot(S, PVn.reshape(M, -1), out=PRn.reshape(M, -1))
            PRn *= h2
            PRn += pr0
            er = float(np.abs(PRn - PR).max()) / scale_r
            ev = float(np.abs(PVn - PV).max()) / scale_v
            PR, PRn = PRn, PR
            PV, PVn = PVn, PV
            if not (np.isfinite(er) and np.isfinite(ev)):
                return PropagationStatus.NONFINITE_STATE
            if er <= 1e-12 and ev <= 1e-12:
                break
        else:
            return PropagationStatus.NOT_CONVERGED
        phi[0:3] = PR[-1]
        phi[3:6] = PV[-1]
        self.last_stm_nodes = (PR, PV)
        return PropagationStatus.OK
