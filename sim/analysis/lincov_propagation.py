"""The covariance analysis's propagation between two events, as one batch.

Between two events of the schedule (`sim.analysis.lincov_schedule`: a dwell's mid, its end, a
TCM) the covariances only propagate, P <- F_k P F_k^T + Q per cycle, and the sensitivity
S <- F_k S. Over the L cycles of such an interval from epoch a, with Phi_j = F_{a+j-1} ... F_a
(the cycles' STMs multiplied in the order the per-cycle loop multiplied them) and
Qacc_j = F_{a+j-1} Qacc_{j-1} F_{a+j-1}^T + Q (Qacc_0 = 0: the process noise gathered since a),

    P_{a+j} = Phi_j P_a Phi_j^T + Qacc_j,      S_{a+j} = Phi_j S_a + Gacc_j,

the same sums as the per-cycle recursion, associated otherwise (equal to rounding); Gacc_j =
F_{a+j-1} Gacc_{j-1} + G_{a+j-1} gathers the forcing of the consider parameters that act on the
dynamics (the ephemeris offsets' columns of S; zero for the others). Phi, Qacc and Gacc depend
on the STMs, Q and the forcing alone, not on the covariance, so they are built for every
interval at once before the covariance is run (one batched product per cycle of the longest
interval); the run then costs a few array operations per interval instead of per cycle.

The constant states (the pulsar-direction angles after the navigation states) have an identity
STM and no process noise (`flightnav.state_model`), so only the first `n_move` rows move:
P_mm <- F P_mm F^T + Q, P_mc <- F P_mc, P_cc and S_c stay; all products are of that size (9
against the filter's 15 on the default cruise: a third of the work). Where F or Q do not have
that form every state moves. `tests/test_lincov_fast.py` holds the result against the plain
per-cycle loop over all the states.
"""

from __future__ import annotations

import numpy as np


def moving_states(F, Qs, n_nav: int) -> int:
    """n_nav if F is block diagonal with identity on the states from n_nav on and Q is zero there,
    else all of them."""
    n = F.shape[1]
    if n_nav >= n:
        return n
    c = slice(n_nav, n)
    if (np.any(F[:, :n_nav, c]) or np.any(F[:, c, :n_nav]) or np.any(Qs[:, c, :])
            or np.any(Qs[:, :, c]) or not np.all(F[:, c, c] == np.eye(n - n_nav))):
        return n
    return n_nav


class Propagation:
    """Phi and Qacc of every interval; `run` carries the covariances over one.

    Parameters
    ----------
    F : ndarray (K, n, n)
        The STM of each cycle.
    Qs : ndarray (4, n, n)
        Process noise per cycle of the four covariances; only Qs[0] and Qs[2] are nonzero (the
        filter's, the world's process-noise part: `sim.analysis.lincov.PART_*`).
    starts, lengths : sequences of int
        The intervals [start, start + length) of cycles, disjoint and covering 0 .. K.
    n_nav : int
        The navigation states (first `n_nav`), the only ones that may move.
    forcing : ndarray (K, 6, m_e), optional
        Each cycle's addition to rows 0..5 of S's columns forcing_col0 .. forcing_col0 + m_e.
    """

    def __init__(self, F, Qs, starts, lengths, n_nav: int, forcing=None, forcing_col0: int = 0):
        K, n, _ = F.shape
        if n_nav > min(n, 9):
            raise ValueError("at most 9 navigation states, and no more than the filter's")
        if np.any(Qs[1]) or np.any(Qs[3]):
            raise ValueError("process noise only on the filter's part and the world's")
        d = self.n_move = moving_states(F, Qs, n_nav)
        self.n, self.n_nav = n, n_nav
        self._phi_full = np.eye(n)
        starts = np.asarray(starts, dtype=np.int64)
        lengths = np.asarray(lengths, dtype=np.int64)
        keep = lengths > 0
        starts, lengths = starts[keep], lengths[keep]
        Fm = F[:, :d, :d]
        # phi[e]: Phi from the start of e's interval to epoch e; q[e, a, p, b]: Qacc of part
        # 2 p (the filter's, the world's), the layout the run adds it in
        self.phi = np.empty((K + 1, d, d))
        self.q = np.empty((K + 1, d, 2, d))
        q_step = np.ascontiguousarray(Qs[0::2, :d, :d].transpose(1, 0, 2))     # (d, 2, d)
        e = starts + 1
        self.phi[e] = Fm[starts]
        self.q[e] = q_step
        self.g, self.g_col0 = None, int(forcing_col0)
        if forcing is not None and forcing.shape[-1]:
            self.g = np.zeros((K + 1, d, forcing.shape[-1]))
            self.g[e, :6] = forcing[starts]
        for j in range(1, int(lengths.max()) if len(lengths) else 0):
            e = starts[lengths > j] + j + 1
            Fj = Fm[e - 1]
            self.phi[e] = np.matmul(Fj, self.phi[e - 1])
            B = len(e)
            # F Q_p F^T for both parts: F times the (d, 2d) side by side, then read as (2d, d)
            # times F^T
            FQ = np.matmul(Fj, self.q[e - 1].reshape(B, d, 2 * d))
            FQF = np.matmul(FQ.reshape(B, 2 * d, d), Fj.transpose(0, 2, 1))
            self.q[e] = FQF.reshape(B, d, 2, d) + q_step
            if self.g is not None:
                self.g[e] = np.matmul(Fj, self.g[e - 1])
                self.g[e, :6] += forcing[e - 1]

    def phi_full(self, e):
        """(n, n) Phi of the interval ending at epoch e, the constant states' identity included
        (a work array, valid until the next call)."""
        d = self.n_move
        self._phi_full[:d, :d] = self.phi[e]
        return self._phi_full

    def run(self, a, b, W, out_P, out_C, out_S):
        """Carry W from epoch a to b in place, writing epochs a + 1 .. b of out_P
        (4, K + 1, 9, 9), out_C (K + 1, 9, 9) and out_S (K + 1, 9, m) (their first ns rows).

        W (n, 5 n + m): five covariances side by side, W[x, i n + y] = P_i[x, y] (the filter's,
        the three random parts, the consider part S C S^T), then S."""
        n, d, L = self.n, self.n_move, b - a
        ns = self.n_nav
        w_cov = 5 * n
        phi = self.phi[a + 1:b + 1]
        T = (phi.reshape(L * d, d) @ W[:d]).reshape(L, d, W.shape[1])  # Phi_j [P_i rows | S]
        Tmm = np.ascontiguousarray(T[:, :, :w_cov].reshape(L, d, 5, n)[..., :d])
        Z = np.matmul(Tmm.reshape(L, 5 * d, d), phi.transpose(0, 2, 1)).reshape(L, d, 5, d)
        Z[:, :, 0:4:2, :] += self.q[a + 1:b + 1]                     # Phi_j P_i Phi_j^T + Qacc_j
        out_P[:, a + 1:b + 1, :ns, :ns] = Z[:, :ns, :4, :ns].transpose(2, 0, 1, 3)
        out_C[a + 1:b + 1, :ns, :ns] = Z[:, :ns, 4, :ns]
        out_S[a + 1:b + 1, :ns] = T[:, :ns, w_cov:]
        if self.g is not None:
            c0 = self.g_col0
            T[:, :, w_cov + c0:] += self.g[a + 1:b + 1]
            out_S[a + 1:b + 1, :ns, c0:] = T[:, :ns, w_cov + c0:]
        X = W[:, :w_cov].reshape(n, 5, n)
        X[:d, :, :d] = Z[-1]
        if d < n:
            X[:d, :, d:] = T[-1, :, :w_cov].reshape(d, 5, n)[:, :, d:]      # Phi P_mc
            X[d:, :, :d] = np.matmul(X[d:, :, :d], phi[-1].T)               # P_cm Phi^T
        W[:d, w_cov:] = T[-1, :, w_cov:]
