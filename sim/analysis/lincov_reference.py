"""The reference trajectory of a covariance analysis and the filter's STM of every cycle on it.

The flight's state model (`flightnav.state_model.StateModel`) reads each cycle's state and STM
off one Picard segment of its propagator (`flightnav.grid_segment.GridSegment`) per
dwell-and-slew interval, re-propagated after every update. With no photons the estimate never
jumps, so the reference is one trajectory: here the same propagator is read the same way over
segments of `SEGMENT_DAYS` (within the propagator's node rule, far fewer of them) and
the per-cycle STMs are laid out in the filter's state order as `StateModel.step` lays them
(craft block, SRP-scale column, the clock's [[1, dt], [0, 1]], identity for the constant
states). `tests/test_lincov.py` checks the result against `StateModel.step` cycle by cycle.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.grid_segment import grid_matrices
from flightnav.status import PropagationStatus

SEGMENT_DAYS = 10.0


class _Segments:
    """Picard segments of the flight propagator read at the cycle epochs (the reading of
    `flightnav.grid_segment.GridSegment._read_nodes`, whose constructor tabulates every length
    up to its maximum: here only the lengths met are tabulated, once)."""

    def __init__(self, prop, cycle_s):
        self.prop, self.cycle_s = prop, float(cycle_s)
        self._mats = {}

    def build(self, x_dyn, t_s, m):
        """(status, states (m + 1, n), per-cycle STMs (m, n, n)) of m cycles from x_dyn."""
        prop = self.prop
        status, x_end, _, _ = prop.propagate(x_dyn, t_s, m * self.cycle_s, with_stm=True,
                                             n_steps=1)
        if status != PropagationStatus.OK:
            return status, None, None
        if m not in self._mats:
            self._mats[m] = grid_matrices(prop.degree_for(m * self.cycle_s), m)[0]
        E = self._mats[m]
        _, R, V, _ = prop.last_nodes
        PR, PV = prop.last_stm_nodes
        n = prop.n
        X = np.zeros((m + 1, n))
        X[:, 0:3] = E @ R
        X[:, 3:6] = E @ V
        if n == 7:
            X[:, 6] = x_dyn[6]
        X[0], X[m] = x_dyn, x_end
        pn = np.zeros((E.shape[1], n, n))
        pn[:, 0:3], pn[:, 3:6] = PR, PV
        if n == 7:
            pn[:, 6, 6] = 1.0
        phi = (E @ pn.reshape(E.shape[1], n * n)).reshape(m + 1, n, n)
        phi[0] = np.eye(n)
        d = np.ones(n)
        d[3:6] = m * self.cycle_s               # velocity scaled: matrices of order one
        to_scaled = d[:, None] / d[None, :]
        ps = phi * to_scaled
        fs_t = np.linalg.solve(ps[:-1].transpose(0, 2, 1), ps[1:].transpose(0, 2, 1))
        F = fs_t.transpose(0, 2, 1) / to_scaled
        if not np.all(np.isfinite(F)):
            return PropagationStatus.NONFINITE_STATE, None, None
        return PropagationStatus.OK, X, F


def reference_stms(model, x0, t0_s: float, cycle_s: float, n_cycles: int,
                   segment_days: float = SEGMENT_DAYS):
    """(x (K + 1, n), F (K, n, n)) along the reference from filter state x0 at TDB t0_s.

    `model` is the flight's `StateModel` (its propagator, state sizes); raises RuntimeError if a
    segment cannot be propagated (the reference leaves the ephemeris, say)."""
    n, ns, est = model.n_filter, model.n_state, model.estimate_srp
    prop = model.propagator
    segs = _Segments(prop, cycle_s)
    long_cycles = max(1, int(segment_days * DAY_S // cycle_s))
    day_cycles = max(1, int(DAY_S // cycle_s))
    xs = np.zeros((n_cycles + 1, n))
    F = np.zeros((n_cycles, n, n))
    xs[0] = x0
    x_dyn = np.zeros(prop.n)
    k = 0
    while k < n_cycles:
        x_dyn[:6] = xs[k, :6]
        if est:
            x_dyn[6] = xs[k, 8]
        t = t0_s + k * cycle_s
        # a long segment; where it does not converge (close to a planet), a day
        for length in (long_cycles, day_cycles):
            m = min(length, n_cycles - k)
            st, X, Fd = segs.build(x_dyn, t, m)
            if st == PropagationStatus.OK:
                break
        if st != PropagationStatus.OK:
            raise RuntimeError(f"reference propagation failed at cycle {k} (status {int(st)})")
        sl = slice(k, k + m)
        xs[k + 1:k + m + 1, :6] = X[1:, :6]
        xs[k + 1:k + m + 1, 6:] = xs[k, 6:]
        phid = Fd
        F[sl, :6, :6] = phid[:, :6, :6]
        F[sl, 6, 6] = F[sl, 7, 7] = 1.0
        F[sl, 6, 7] = cycle_s
        if n > ns:
            idx = np.arange(ns, n)
            F[sl, idx, idx] = 1.0
        if est:
            xs[k + 1:k + m + 1, 8] = X[1:, 6]
            F[sl, :6, 8] = phid[:, :6, 6]
            F[sl, 8, 8] = 1.0
        # the clock bias follows its drift (zero on the reference)
        xs[k + 1:k + m + 1, 6] = xs[k, 6] + xs[k, 7] * cycle_s * np.arange(1, m + 1)
        k += m
    return xs, F
