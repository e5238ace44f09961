"""Snapshot absolute navigation: position (and clock offset) from the pulse phases of several
pulsars at one epoch, with integer-cycle ambiguity resolution (the paper's Equation 1).

Measurement model
-----------------
For pulsar i with unit vector ``n_i`` and period ``P_i`` (wavelength ``lambda_i = c P_i``), the
phase measured at the craft relative to the SSB prediction at the same clock reading is
``phi_i`` cycles, and::

    lambda_i (N_i + phi_i) = n_i . r - c b      (rows [n_i', 1], unknowns [r; -c b])

with ``N_i`` an unknown integer and ``b`` the clock offset (clock reading minus true time). With a
good clock ``b`` is given and the rows are ``n_i'``. The caller supplies phases from which the
higher-order barycentric terms (parallax, Shapiro) have been removed using the a-priori position;
they change by far less than a wavelength across any a-priori region this solver accepts.

Ambiguity resolution
--------------------
The a-priori region is a Gaussian (mean ``x0``, covariance ``P0``) on the unknowns. The solver
picks the k = 3 (good clock) or 4 (clock estimated) pulsars whose wavelengths are longest relative
to the a-priori spread along their directions (the fewest integer candidates) and whose rows are
well conditioned, enumerates every integer vector for them inside ``gate_sigma`` a-priori sigmas,
solves each candidate, rounds the remaining pulsars' cycles to the nearest integer, and forms the
weighted least-squares solution of all m pulsars. A candidate is consistent when its measurement
chi-square (m - k degrees of freedom) and its distance from the a-priori mean (k degrees of
freedom, covariance ``P0 + P``) both pass at probability ``gate_probability``. One consistent
candidate: ``SnapshotStatus.OK``; several: ``SnapshotStatus.AMBIGUOUS`` (the best one is returned, with the
count and the runner-up's score); none: ``SnapshotStatus.NO_SOLUTION``. Extra pulsars, longer-period
pulsars and smaller a-priori regions shrink the search; with m = k only the prior separates the
candidates, so the a-priori region must be smaller than the candidate lattice spacing.

The returned covariance is that of the measurements alone (the prior only selects the integers),
so the solution can start the EKF without a ground fix.

Flight code: work arrays are allocated once at construction; the enumeration runs in fixed-size
chunks with a bounded candidate count; faults are status values.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ephemeris.constants import C_MPS
from flightnav.chi2 import quantile as chi2_quantile
from flightnav.interfaces import IDX_CLOCK_BIAS, IDX_CLOCK_DRIFT, IDX_R, IDX_SRP_SCALE, IDX_V
from flightnav.status import SnapshotStatus, name_of


_MAX_BASIS_CONDITION = 1e3


@dataclass
class SnapshotSolution:
    """Result of :meth:`SnapshotSolver.solve`.

    Attributes
    ----------
    status : int
        One of the ``SNAPSHOT_*`` codes; position and covariance are meaningful for OK and
        AMBIGUOUS (the best candidate).
    position_m : ndarray (3,)
    clock_offset_s : float
        Estimated clock offset, or the given one with a good clock.
    covariance : ndarray (4, 4)
        Covariance of [x, y, z (m), clock offset (s)] from the measurements; the clock row and
        column are zero with a good clock.
    cycles : ndarray of int64 (m,)
        Integer cycles N_i of the returned solution.
    n_searched, n_consistent : int
        Candidates enumerated and candidates that passed both gates.
    chi2, prior_distance2 : float
        Measurement chi-square (``dof`` degrees of freedom) and squared Mahalanobis distance from
        the a-priori mean of the returned solution.
    runner_up_score : float
        chi2 + prior_distance2 of the second-best consistent candidate (inf if none).
    dof : int
    """

    status: int
    position_m: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    clock_offset_s: float = float("nan")
    covariance: np.ndarray = field(default_factory=lambda: np.full((4, 4), np.nan))
    cycles: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    n_searched: int = 0
    n_consistent: int = 0
    chi2: float = float("nan")
    prior_distance2: float = float("nan")
    runner_up_score: float = float("inf")
    dof: int = 0

    @property
    def status_name(self) -> str:
        return name_of(SnapshotStatus(self.status))


class SnapshotSolver:
    """Integer-cycle search and least-squares solution for one snapshot.

    Parameters
    ----------
    max_pulsars : int
        Largest number of pulsars per snapshot.
    max_candidates : int
        Bound on the integer vectors enumerated; a larger search returns
        ``SnapshotStatus.SEARCH_TOO_LARGE``.
    gate_sigma : float
        Half-width of the searched region along each basis pulsar, in a-priori sigmas.
    gate_probability : float
        Acceptance probability of the chi-square gates.
    chunk : int
        Candidates processed per vectorised step (sets the work-array size).
    """

    def __init__(self, max_pulsars: int = 8, max_candidates: int = 200_000,
                 gate_sigma: float = 5.0, gate_probability: float = 0.9999, chunk: int = 4096):
        self.max_pulsars = int(max_pulsars)
        self.max_candidates = int(max_candidates)
        self.gate_sigma = float(gate_sigma)
        self.chunk = int(chunk)
        self._chi2_meas = np.array([chi2_quantile(gate_probability, d) if d > 0 else np.inf
                                    for d in range(self.max_pulsars + 1)])
        self._chi2_prior = {k: chi2_quantile(gate_probability, k) for k in (3, 4)}
        c, m = self.chunk, self.max_pulsars
        self._rho = np.empty((c, m))
        self._x = np.empty((c, 4))
        self._res = np.empty((c, m))
        self._idx = np.empty(c, dtype=np.int64)
        self._rem = np.empty(c, dtype=np.int64)
        self._cyc = np.empty((c, m), dtype=np.int64)

    def solve(self, unit_vectors, periods_s, phase_cycles, phase_sigma_cycles, prior_position_m,
              prior_position_cov_m2, *, estimate_clock: bool, clock_offset_s: float = 0.0,
              clock_sigma_s: float = 0.0) -> SnapshotSolution:
        """Solve one snapshot.

        Parameters
        ----------
        unit_vectors : ndarray (m, 3)
            Pulsar directions (SSB frame of the position).
        periods_s : ndarray (m,)
            Pulse periods at the epoch.
        phase_cycles : ndarray (m,)
            Measured phase offsets (cycles; only the fraction matters).
        phase_sigma_cycles : ndarray (m,)
            1-sigma of the measured phases (cycles).
        prior_position_m : ndarray (3,)
        prior_position_cov_m2 : ndarray (3, 3)
            A-priori region of the position.
        estimate_clock : bool
            Solve for the clock offset (needs four pulsars) or take ``clock_offset_s`` as known.
        clock_offset_s, clock_sigma_s : float
            A-priori clock offset and its 1-sigma (the searched region when estimated).

        Returns
        -------
        SnapshotSolution
        """
        arrays = self._checked_inputs(unit_vectors, periods_s, phase_cycles, phase_sigma_cycles,
                                      prior_position_m, prior_position_cov_m2, estimate_clock,
                                      clock_offset_s, clock_sigma_s)
        if arrays is None:
            return SnapshotSolution(SnapshotStatus.BAD_INPUT)
        n, period, phase, sig_phase, r0, p0r = arrays
        k = 4 if estimate_clock else 3
        m = n.shape[0]
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        lam = C_MPS * period
        sigma = lam * sig_phase                                    # range 1-sigma (m)
        w = 1.0 / sigma ** 2
        frac = phase - np.floor(phase)

        h, x0, p0, offset = self._linear_model(n, r0, p0r, estimate_clock, clock_offset_s,
                                               clock_sigma_s)

        try:
            hw_factor = scipy.linalg.cho_factor(h.T @ (w[:, None] * h))
        except np.linalg.LinAlgError:
            return SnapshotSolution(SnapshotStatus.SINGULAR_GEOMETRY)
        cov_x = scipy.linalg.cho_solve(hw_factor, np.eye(k))
        if not np.all(np.isfinite(cov_x)) or np.linalg.cond(cov_x) > 1e16:
            return SnapshotSolution(SnapshotStatus.SINGULAR_GEOMETRY)
        gain = cov_x @ (h.T * w)                                   # (k, m)
        try:
            s_factor = scipy.linalg.cho_factor(p0 + cov_x)
        except np.linalg.LinAlgError:
            return SnapshotSolution(SnapshotStatus.BAD_INPUT)

        lo, counts = self._candidate_ranges(h, x0, p0, offset, sigma, lam, frac)

        basis = self._choose_basis(h, counts, k)
        if basis is None:
            return SnapshotSolution(SnapshotStatus.SINGULAR_GEOMETRY)
        radices = counts[basis]
        total = int(np.prod(radices.astype(float))) if np.all(radices > 0) else 0
        if np.prod(radices.astype(float)) > self.max_candidates:
            return SnapshotSolution(SnapshotStatus.SEARCH_TOO_LARGE, n_searched=0)
        others = np.array([i for i in range(m) if i not in set(basis.tolist())], dtype=np.int64)
        h_basis = h[basis]

        dof = m - k
        chi2_gate = self._chi2_meas[dof]
        prior_gate = self._chi2_prior[k]
        best, runner_up, n_consistent, best_chi2, best_d2 = self._search(
            total, basis, radices, lo, lam, frac, offset, h, h_basis, others, gain, w, x0,
            s_factor, chi2_gate, prior_gate, m, k)
        if n_consistent == 0:
            return SnapshotSolution(SnapshotStatus.NO_SOLUTION, n_searched=total, dof=dof)
        return self._solution(best[2], lam, frac, offset, gain, cov_x, estimate_clock,
                              clock_offset_s, total, n_consistent, best_chi2, best_d2,
                              runner_up, dof)

    def _checked_inputs(self, unit_vectors, periods_s, phase_cycles, phase_sigma_cycles,
                        prior_position_m, prior_position_cov_m2, estimate_clock, clock_offset_s,
                        clock_sigma_s):
        """The inputs as float arrays, or None when any is malformed or out of range."""
        try:
            n = np.asarray(unit_vectors, dtype=float)
            period = np.asarray(periods_s, dtype=float)
            phase = np.asarray(phase_cycles, dtype=float)
            sig_phase = np.asarray(phase_sigma_cycles, dtype=float)
            r0 = np.asarray(prior_position_m, dtype=float)
            p0r = np.asarray(prior_position_cov_m2, dtype=float)
        except (TypeError, ValueError):
            return None
        k = 4 if estimate_clock else 3
        m = n.shape[0] if n.ndim == 2 else 0
        if (n.ndim != 2 or n.shape[1] != 3 or m < k or m > self.max_pulsars
                or period.shape != (m,) or phase.shape != (m,) or sig_phase.shape != (m,)
                or r0.shape != (3,) or p0r.shape != (3, 3)
                or not all(np.all(np.isfinite(a)) for a in (n, period, phase, sig_phase, r0, p0r))
                or np.any(period <= 0) or np.any(sig_phase <= 0)
                or not np.isfinite(clock_offset_s) or not np.isfinite(clock_sigma_s)
                or (estimate_clock and clock_sigma_s <= 0)):
            return None
        return n, period, phase, sig_phase, r0, p0r

    def _candidate_ranges(self, h, x0, p0, offset, sigma, lam, frac):
        """Lowest integer cycle count and number of candidates per pulsar inside the a-priori
        region (gate_sigma times the predicted spread)."""
        rho0 = h @ x0 - offset
        spread = np.sqrt(np.einsum("ij,jk,ik->i", h, p0, h) + sigma ** 2)
        lo = np.ceil((rho0 - self.gate_sigma * spread) / lam - frac).astype(np.int64)
        hi = np.floor((rho0 + self.gate_sigma * spread) / lam - frac).astype(np.int64)
        return lo, np.maximum(hi - lo + 1, 0)

    @staticmethod
    def _linear_model(n, r0, p0r, estimate_clock, clock_offset_s, clock_sigma_s):
        """(H, prior x0, prior covariance, known range offset) of the unknowns."""
        m = n.shape[0]
        # Unknowns x = [r; -c b]; with a good clock x = r and the known clock term moves left.
        if estimate_clock:
            h = np.hstack([n, np.ones((m, 1))])
            x0 = np.concatenate([r0, [-C_MPS * clock_offset_s]])
            p0 = np.zeros((4, 4))
            p0[:3, :3] = p0r
            p0[3, 3] = (C_MPS * clock_sigma_s) ** 2
            offset = np.zeros(m)
        else:
            h = n
            x0 = r0
            p0 = p0r
            offset = np.full(m, C_MPS * clock_offset_s)          # rho + c b = n . r
        return h, x0, p0, offset

    def _search(self, total, basis, radices, lo, lam, frac, offset, h, h_basis, others, gain, w,
                x0, s_factor, chi2_gate, prior_gate, m, k):
        """Enumerate the integer candidates in chunks; the best two consistent scores."""
        best = (np.inf, -1, None)          # score, candidate index, cycles
        runner_up = np.inf
        n_consistent = 0
        best_chi2 = best_d2 = np.nan
        for start in range(0, total, self.chunk):
            stop = min(start + self.chunk, total)
            c = stop - start
            idx = self._idx[:c]
            idx[:] = np.arange(start, stop)
            rho = self._rho[:c, :m]
            cyc = self._cyc[:c, :m]
            rem = self._rem[:c]
            rem[:] = idx
            for j, b in enumerate(basis):
                digit = rem % radices[j]
                rem //= radices[j]
                cyc[:, b] = lo[b] + digit
            rho[:, basis] = lam[basis] * (cyc[:, basis] + frac[basis]) + offset[basis]
            xb = np.linalg.solve(h_basis, rho[:, basis].T).T         # (c, k)
            if others.size:
                pred = xb @ h[others].T - offset[others]
                cyc[:, others] = np.rint(pred / lam[others] - frac[others]).astype(np.int64)
                rho[:, others] = lam[others] * (cyc[:, others] + frac[others]) + offset[others]
            x = self._x[:c, :k]
            x[:] = rho @ gain.T
            res = self._res[:c, :m]
            res[:] = rho - x @ h.T
            chi2 = np.sum(w * res * res, axis=1)
            dx = x - x0
            d2 = np.sum(dx * scipy.linalg.cho_solve(s_factor, dx.T).T, axis=1)
            ok = (chi2 <= chi2_gate) & (d2 <= prior_gate)
            n_ok = int(np.count_nonzero(ok))
            if n_ok == 0:
                continue
            n_consistent += n_ok
            score = np.where(ok, chi2 + d2, np.inf)
            order = np.argsort(score)[:2]
            for rank, i in enumerate(order):
                if not np.isfinite(score[i]):
                    break
                if score[i] < best[0]:
                    runner_up = min(runner_up, best[0])
                    best = (float(score[i]), int(idx[i]), cyc[i].copy())
                    best_chi2, best_d2 = float(chi2[i]), float(d2[i])
                else:
                    runner_up = min(runner_up, float(score[i]))

        return best, runner_up, n_consistent, best_chi2, best_d2

    @staticmethod
    def _solution(cycles, lam, frac, offset, gain, cov_x, estimate_clock, clock_offset_s, total,
                  n_consistent, best_chi2, best_d2, runner_up, dof):
        """The position (and clock) of the best candidate with its covariance."""
        rho = lam * (cycles + frac) + offset
        x = gain @ rho
        cov = np.zeros((4, 4))
        cov[:3, :3] = cov_x[:3, :3]
        if estimate_clock:
            clock = -x[3] / C_MPS
            cov[:3, 3] = cov[3, :3] = -cov_x[:3, 3] / C_MPS
            cov[3, 3] = cov_x[3, 3] / C_MPS ** 2
        else:
            clock = float(clock_offset_s)
        status = SnapshotStatus.OK if n_consistent == 1 else SnapshotStatus.AMBIGUOUS
        return SnapshotSolution(status, x[:3].copy(), float(clock), cov, cycles, total,
                                n_consistent, best_chi2, best_d2, runner_up, dof)


    @staticmethod
    def _choose_basis(h: np.ndarray, counts: np.ndarray, k: int):
        """The k well-conditioned rows with the fewest integer candidates (bounded: C(m, k))."""
        m = h.shape[0]
        best, best_size = None, np.inf
        for combo in itertools.combinations(range(m), k):
            rows = h[list(combo)]
            if np.linalg.cond(rows) > _MAX_BASIS_CONDITION:
                continue
            size = float(np.prod(np.maximum(counts[list(combo)], 1).astype(float)))
            if size < best_size:
                best, best_size = np.array(combo, dtype=np.int64), size
        return best


def nav_state_from_snapshot(solution: SnapshotSolution, velocity_mps, velocity_cov_mps2, *,
                            clock_sigma_s: float = 0.0, clock_drift: float = 0.0,
                            clock_drift_sigma: float = 1e-11, srp_scale: float = 1.0,
                            srp_scale_sigma: float = 0.1):
    """Initial navigator state and covariance from a snapshot fix (no ground fix needed).

    The layout is ``flightnav.interfaces`` ``IDX_*``: [r (m), v (m/s), c b (m), c d (m/s),
    srp_scale]. The snapshot gives r and (with four or more pulsars) b with their covariance;
    velocity, clock drift and the SRP scale come from the a-priori knowledge passed here. With a
    good clock the snapshot's clock variance is zero and ``clock_sigma_s`` is used instead.

    Returns
    -------
    status : int
        ``SnapshotStatus.OK``, or the solution's status when it is not OK (x and P are then NaN), or
        ``SnapshotStatus.BAD_INPUT``.
    x : ndarray (9,)
    P : ndarray (9, 9)
    """
    x = np.full(9, np.nan)
    p = np.full((9, 9), np.nan)
    if solution.status != SnapshotStatus.OK:
        return solution.status, x, p
    v = np.asarray(velocity_mps, dtype=float)
    pv = np.asarray(velocity_cov_mps2, dtype=float)
    if v.shape != (3,) or pv.shape != (3, 3) or not (np.all(np.isfinite(v))
                                                     and np.all(np.isfinite(pv))):
        return SnapshotStatus.BAD_INPUT, x, p
    x[IDX_R] = solution.position_m
    x[IDX_V] = v
    x[IDX_CLOCK_BIAS] = C_MPS * solution.clock_offset_s
    x[IDX_CLOCK_DRIFT] = C_MPS * clock_drift
    x[IDX_SRP_SCALE] = srp_scale
    p[:] = 0.0
    p[IDX_R, IDX_R] = solution.covariance[:3, :3]
    p[IDX_V, IDX_V] = pv
    cb_var = C_MPS ** 2 * solution.covariance[3, 3]
    if cb_var > 0:
        p[IDX_R, IDX_CLOCK_BIAS] = C_MPS * solution.covariance[:3, 3]
        p[IDX_CLOCK_BIAS, IDX_R] = C_MPS * solution.covariance[3, :3]
    else:
        cb_var = (C_MPS * clock_sigma_s) ** 2
    p[IDX_CLOCK_BIAS, IDX_CLOCK_BIAS] = cb_var
    p[IDX_CLOCK_DRIFT, IDX_CLOCK_DRIFT] = (C_MPS * clock_drift_sigma) ** 2
    p[IDX_SRP_SCALE, IDX_SRP_SCALE] = srp_scale_sigma ** 2
    p = 0.5 * (p + p.T)
    try:
        np.linalg.cholesky(p)
    except np.linalg.LinAlgError:
        return SnapshotStatus.BAD_INPUT, np.full(9, np.nan), np.full((9, 9), np.nan)
    return SnapshotStatus.OK, x, p
