"""Propagation once per segment of the cycle grid, read off cycle by cycle (dense output).

The executive advances the filter one cycle at a time, but between two measurement updates the
state follows one trajectory: propagating it once over the whole interval (one Chebyshev-Picard
segment of `m` cycles) and reading the state, STM and TDB - tau increment of each cycle off the
segment's polynomial costs one ephemeris load and one set of force passes instead of `m`.

Per segment (`build`): one `FixedStepPropagator` call over ``m * cycle_s`` (one Picard segment,
with its STM), then, from the converged nodes,

* the state at each cycle epoch: the Chebyshev interpolant of the nodes (``E @ nodes``, E
  precomputed per segment length);
* the STM from the segment start to each epoch, Phi(j), likewise, and the per-cycle STM
  ``F_j = Phi(j+1) Phi(j)^-1``, solved in scaled units (velocity times the segment length, so
  that the matrices are of order one and the solve keeps its digits);
* the TDB - tau increment of each cycle: the integral of the proper-time rate interpolant
  between the two epochs (an integration matrix, precomputed, like the propagator's own).

Per cycle (`next`): the segment serves the call when it is valid, the call is the next cycle of
it (start epoch and one cycle's length) and the state handed in is, bit for bit, the state it
handed out last (so a change the caller forgot to `invalidate` cannot use a stale trajectory).
Otherwise it builds a new segment from the state handed in; a segment that cannot be built
(ephemeris window, no convergence) hands the cycle back to the per-call propagation, which then
runs for `max_cycles` cycles before the next attempt (status values, never an exception).

Memory: every array, and the matrices for every segment length 1..max_cycles, is allocated at
construction; numpy's batched solve makes small temporaries once per segment.
"""

from __future__ import annotations

import math

import numpy as np

from flightnav.cycle_grid import cycle_at_s
from flightnav.propagator import MAX_PICARD_STEP_S
from flightnav.status import PropagationStatus


def grid_matrices(degree: int, m: int):
    """Interpolation and integration matrices from the Chebyshev-Gauss-Lobatto nodes of
    `degree` to the m + 1 equally spaced epochs of a segment (fractions j / m).

    ``(E @ f)[j]`` is the degree-`degree` interpolant of the node values f at epoch j;
    ``(I @ f)[j]`` its integral from the segment start to epoch j, on the [-1, 1] scale.
    """
    from numpy.polynomial import chebyshev as C

    tau_nodes = -np.cos(np.pi * np.arange(degree + 1) / degree)
    v_inv = np.linalg.inv(C.chebvander(tau_nodes, degree))
    tau_grid = 2.0 * np.arange(m + 1) / m - 1.0
    E = C.chebvander(tau_grid, degree) @ v_inv
    I = np.empty((m + 1, degree + 1))
    for i in range(degree + 1):
        I[:, i] = C.chebval(tau_grid, C.chebint(v_inv[:, i], lbnd=-1.0))
    return E, I


class GridSegment:
    """One Picard segment over up to `max_cycles` cycles of length `cycle_s`, read per cycle.

    Parameters
    ----------
    propagator : flightnav.propagator.FixedStepPropagator
        A Picard propagator (its state size ``n`` is the segment's).
    cycle_s : float
        Executive cycle (s).
    max_cycles : int
        Segment length in cycles (clamped to the Picard segment limit and, per build, to the
        ephemeris window).
    """

    def __init__(self, propagator, cycle_s: float, max_cycles: int):
        if propagator.method != "picard":
            raise ValueError(f"GridSegment: needs the Picard propagator, got {propagator.method!r}")
        self.prop = propagator
        self.cycle_s = float(cycle_s)
        limit = max(1, cycle_at_s(MAX_PICARD_STEP_S, self.cycle_s))   # whole cycles in a step
        self.max_cycles = max(1, min(int(max_cycles), limit))
        n = propagator.n
        self._E, self._I = [], []
        for m in range(1, self.max_cycles + 1):
            E, I = grid_matrices(propagator.degree_for(m * self.cycle_s), m)
            self._E.append(E)
            self._I.append(I)
        m_max, nodes_max = self.max_cycles, max(E.shape[1] for E in self._E)
        self.x = np.zeros((m_max + 1, n))            # state at each cycle epoch
        self.phi = np.zeros((m_max + 1, n, n))       # STM from the segment start
        self.phi_cycle = np.zeros((m_max, n, n))     # STM of each cycle
        self.dtau = np.zeros(m_max)                  # TDB - tau increment of each cycle (s)
        self._cum = np.zeros(m_max + 1)
        self._pn = np.zeros((nodes_max, n, n))
        self._scale = np.ones(n)
        self._eye = np.eye(n)
        self.t0_s = 0.0
        self.n_cycles = 0
        self.cursor = 0
        self.valid = False
        self._backoff = 0
        self.n_built = 0              # segments propagated
        self.n_served = 0             # cycles read off a segment
        self.n_failed = 0             # segments that could not be built (per-call fallback)
        self.n_stale = 0              # states handed in that differed from the segment's

    def invalidate(self) -> None:
        """The state changed outside the time update: the next call re-propagates."""
        self.valid = False

    def next(self, x, t_s: float, dt_s: float):
        """(status, x_new, Phi, tdb_minus_tau_increment_s) of the cycle from TDB `t_s`, or
        None when this call is not one cycle of a segment (the caller propagates itself)."""
        if abs(dt_s - self.cycle_s) > 1e-9 * self.cycle_s:
            return None
        if not self._serves(x, t_s):
            if self._backoff > 0:
                self._backoff -= 1
                return None
            if self.build(x, t_s) != PropagationStatus.OK:
                self.n_failed += 1
                self._backoff = self.max_cycles
                return None
        j = self.cursor
        self.cursor = j + 1
        self.n_served += 1
        return PropagationStatus.OK, self.x[j + 1], self.phi_cycle[j], float(self.dtau[j])

    def _serves(self, x, t_s) -> bool:
        if not self.valid or self.cursor >= self.n_cycles:
            return False
        if abs(t_s - (self.t0_s + self.cursor * self.cycle_s)) > 1e-6:
            return False
        # np.array_equal of two float vectors of one length (-0.0 == 0.0, NaN != NaN), as lists:
        # a fraction of its cost
        if x.tolist() != self.x[self.cursor].tolist():
            self.n_stale += 1
            return False
        return True

    def build(self, x, t_s: float) -> int:
        """Propagate a new segment from state `x` at TDB `t_s`; a PropagationStatus."""
        self.valid = False
        prop = self.prop
        room = (prop.dynamics.end_s - t_s) / self.cycle_s
        m = min(self.max_cycles, int(math.floor(room + 1e-9)) if np.isfinite(room) else 0)
        if m < 1:
            return PropagationStatus.EPHEMERIS_WINDOW
        status, x_end, _, _ = prop.propagate(x, t_s, m * self.cycle_s, with_stm=True, n_steps=1)
        if status != PropagationStatus.OK:
            return status
        status = self._read_nodes(x, x_end, m)
        if status != PropagationStatus.OK:
            return status
        self.t0_s = float(t_s)
        self.n_cycles = m
        self.cursor = 0
        self.valid = True
        self.n_built += 1
        return PropagationStatus.OK

    def _read_nodes(self, x, x_end, m):
        """States, STMs and TDB - tau increments at the m + 1 epochs from the segment's nodes."""
        _, R, V, rate = self.prop.last_nodes
        PR, PV = self.prop.last_stm_nodes
        E, I = self._E[m - 1], self._I[m - 1]
        M, n = E.shape[1], self.prop.n
        X = self.x[: m + 1]
        np.matmul(E, R, out=X[:, 0:3])
        np.matmul(E, V, out=X[:, 3:6])
        if n == 7:
            X[:, 6] = x[6]
        X[0] = x
        X[m] = x_end
        pn = self._pn[:M]
        pn[:, 0:3] = PR
        pn[:, 3:6] = PV
        if n == 7:
            pn[:, 6] = self._eye[6]
        phi = self.phi[: m + 1]
        np.matmul(E, pn.reshape(M, n * n), out=phi.reshape(m + 1, n * n))
        phi[0] = self._eye
        if not self._cycle_stms(phi, m):
            return PropagationStatus.NONFINITE_STATE
        half = 0.5 * m * self.cycle_s
        cum = self._cum[: m + 1]
        np.matmul(I, rate, out=cum)
        cum *= half
        np.subtract(cum[1:], cum[:-1], out=self.dtau[:m])
        return PropagationStatus.OK

    def _cycle_stms(self, phi, m):
        """F_j = Phi(j+1) Phi(j)^-1 in units where velocity is scaled by the segment length;
        False when a Phi(j) is singular or the result is not finite."""
        d = self._scale
        d[3:6] = m * self.cycle_s
        to_scaled = d[:, None] / d[None, :]
        ps = phi * to_scaled                              # D Phi D^-1 (temporary, per segment)
        # F_s = Ps(j+1) Ps(j)^-1  <=>  F_s' = solve(Ps(j)', Ps(j+1)')
        try:
            fs_t = np.linalg.solve(ps[:-1].transpose(0, 2, 1), ps[1:].transpose(0, 2, 1))
        except np.linalg.LinAlgError:
            return False
        np.multiply(fs_t.transpose(0, 2, 1), 1.0 / to_scaled, out=self.phi_cycle[:m])
        return bool(np.all(np.isfinite(self.phi_cycle[:m])))
