"""SnapshotSolver.solve against a brute-force search written here from the module's definitions.

Reference (flightnav/snapshot.py, module notes): for unknowns x = [r] (good clock, rows n_i', known
range offset c b) or x = [r; -c b] (rows [n_i', 1]), a candidate is an integer vector N; its ranges
rho_i = lambda_i (N_i + frac(phi_i)) + offset_i give the weighted least-squares x (W = diag(1 /
(lambda_i sigma_i)^2)), the chi-square sum W (rho - H x)^2 (m - k degrees of freedom) and the prior
distance (x - x0)' (P0 + C)^-1 (x - x0) (k degrees of freedom, C = (H' W H)^-1); it is consistent
when both are at most scipy's chi2.ppf(gate_probability, dof). The brute force enumerates EVERY
integer vector of ALL pulsars over a range wider than the solver's search (7 a-priori sigmas, the
solver's is 5: `gate_sigma`), solves each with numpy's lstsq, and keeps the consistent ones: the
solver must find the same best one (cycles, position, clock, chi-square, prior distance, covariance
C from numpy's inverse), the same number of consistent candidates and the same runner-up score,
search as many candidates as the basis rows' counts inside 5 sigmas multiply to (the k rows with
the fewest among those of condition number below 1e3), and say OK for one, AMBIGUOUS for several,
NO_SOLUTION for none. The solver's chunk size (4096 by default, 5 here) must not change any result.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.stats import chi2 as chi2_dist

from ephemeris.constants import C_MPS
from flightnav.snapshot import SnapshotSolver, nav_state_from_snapshot
from flightnav.status import SnapshotStatus

P_GATE = 0.9999
PERIODS_S = np.array([0.00155780, 0.00305432, 0.00575745, 0.00525575, 0.0041])


def _directions(rng, m):
    n = rng.standard_normal((m, 3))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def brute_force(n, period, phase, sig, r0, p0r, estimate_clock, b0, sb, width=7.0):
    m = n.shape[0]
    lam = C_MPS * period
    sigma = lam * sig
    w = 1.0 / sigma ** 2
    frac = phase - np.floor(phase)
    if estimate_clock:
        h = np.hstack([n, np.ones((m, 1))])
        x0 = np.append(r0, -C_MPS * b0)
        p0 = np.zeros((4, 4))
        p0[:3, :3], p0[3, 3] = p0r, (C_MPS * sb) ** 2
        offset = np.zeros(m)
    else:
        h, x0, p0, offset = n, r0, p0r, np.full(m, C_MPS * b0)
    k = h.shape[1]
    cov = np.linalg.inv(h.T @ (w[:, None] * h))
    centre = (h @ x0 - offset) / lam - frac
    half = width * np.sqrt(np.einsum("ij,jk,ik->i", h, p0, h) + sigma ** 2) / lam
    ranges = [range(int(np.floor(c - d)), int(np.ceil(c + d)) + 1) for c, d in zip(centre, half)]
    g_meas = chi2_dist.ppf(P_GATE, m - k) if m > k else np.inf
    g_prior = chi2_dist.ppf(P_GATE, k)
    s_inv = np.linalg.inv(p0 + cov)
    sq = np.sqrt(w)
    found = []
    for cyc in itertools.product(*ranges):
        cyc = np.array(cyc)
        rho = lam * (cyc + frac) + offset
        x = np.linalg.lstsq(sq[:, None] * h, sq * rho, rcond=None)[0]
        c2 = float(np.sum(w * (rho - h @ x) ** 2))
        d2 = float((x - x0) @ s_inv @ (x - x0))
        if c2 <= g_meas and d2 <= g_prior:
            found.append((c2 + d2, c2, d2, cyc, x))
    found.sort(key=lambda f: f[0])
    # the search's size: integers N_i with |lambda_i (N_i + frac_i) + offset_i - h_i x0| within
    # 5 predicted sigmas (counted one by one), multiplied over the k rows with the fewest
    counts = []
    for i, r in enumerate(ranges):
        s_i = np.sqrt(h[i] @ p0 @ h[i] + sigma[i] ** 2)
        counts.append(sum(abs(lam[i] * (c + frac[i]) + offset[i] - h[i] @ x0) <= 5.0 * s_i
                          for c in r))
    sizes = []
    for combo in itertools.combinations(range(m), k):
        cond = np.linalg.cond(h[list(combo)])
        assert not 300.0 < cond < 3e3         # clear of the solver's limit, 1e3, either way
        if cond < 1e3:
            sizes.append(int(np.prod([counts[i] for i in combo])))
    return found, cov, k, min(sizes)


def _case(seed, m, estimate_clock, prior_sigma_m, sig_cycles=2e-4):
    rng = np.random.default_rng(seed)
    n = _directions(rng, m)
    period = PERIODS_S[:m]
    r_true = rng.uniform(-1e11, 1e11, 3)
    b_true = 3e-4 if estimate_clock else 1e-5
    rho = n @ r_true - C_MPS * b_true                         # lambda (N + phi) = n.r - c b
    sig = np.full(m, sig_cycles)
    phase = rho / (C_MPS * period) + sig * rng.standard_normal(m)
    r0 = r_true + prior_sigma_m * rng.standard_normal(3)
    p0r = prior_sigma_m ** 2 * np.eye(3)
    b0, sb = (b_true + 2e-7, 1e-5) if estimate_clock else (b_true, 0.0)
    return n, period, phase, sig, r0, p0r, b0, sb


@pytest.mark.parametrize("seed, m, clock, prior_m, expect", [
    (1, 5, False, 2e5, "one"), (2, 4, False, 3e5, "one"), (3, 5, True, 1.5e5, "one"),
    (5, 4, True, 2e5, "one"), (4, 3, False, 4e5, "several"), (6, 3, False, 6e5, "several"),
    (10, 4, True, 4e5, "several"), (11, 5, False, 2e5, "none")])
def test_the_solver_finds_the_brute_force_best_candidate(seed, m, clock, prior_m, expect):
    n, period, phase, sig, r0, p0r, b0, sb = _case(seed, m, clock, prior_m)
    if expect == "none":
        phase[0] += 0.35                  # one pulsar's phase a third of a cycle off
    found, cov, k, n_search = brute_force(n, period, phase, sig, r0, p0r, clock, b0, sb)
    # the cases are of each kind (the comparison below cannot pass on one branch only)
    assert {"one": len(found) == 1, "several": len(found) > 1, "none": not found}[expect]
    sols = [SnapshotSolver(gate_probability=P_GATE, chunk=c).solve(
        n, period, phase, sig, r0, p0r, estimate_clock=clock, clock_offset_s=b0,
        clock_sigma_s=sb) for c in (4096, 5)]
    for sol in sols:
        assert sol.dof == m - k and sol.n_searched == n_search
        assert sol.n_consistent == len(found)
        if not found:
            assert sol.status == SnapshotStatus.NO_SOLUTION
            continue
        assert sol.status == (SnapshotStatus.OK if len(found) == 1 else SnapshotStatus.AMBIGUOUS)
        score, c2, d2, cyc, x = found[0]
        assert sol.cycles.tolist() == cyc.tolist()
        assert np.max(np.abs(sol.position_m - x[:3])) <= 1e-5 * np.sqrt(cov[0, 0] + cov[1, 1] + cov[2, 2]), \
            (sol.position_m - x[:3], np.sqrt(np.trace(cov[:3, :3])))
        assert sol.chi2 == pytest.approx(c2, rel=1e-6, abs=1e-9)
        assert sol.prior_distance2 == pytest.approx(d2, rel=1e-6, abs=1e-9)
        want_runner = found[1][0] if len(found) > 1 else np.inf
        assert sol.runner_up_score == pytest.approx(want_runner, rel=1e-6)
        assert sol.n_searched >= len(found)
        want = np.zeros((4, 4))
        want[:3, :3] = cov[:3, :3]
        if clock:
            # x[3] = -c b: the clock offset and its covariance in seconds
            assert sol.clock_offset_s == pytest.approx(-x[3] / C_MPS, rel=0, abs=1e-12)
            want[:3, 3] = want[3, :3] = -cov[:3, 3] / C_MPS
            want[3, 3] = cov[3, 3] / C_MPS ** 2
        else:
            assert sol.clock_offset_s == b0
        assert np.allclose(sol.covariance, want, rtol=1e-7, atol=0)
    a, b = sols
    assert (a.status, a.n_consistent, a.n_searched) == (b.status, b.n_consistent, b.n_searched)
    assert a.cycles.tolist() == b.cycles.tolist() and a.runner_up_score == b.runner_up_score


def test_nav_state_from_a_clock_snapshot_carries_its_covariance_in_metres():
    """nav_state_from_snapshot's layout (flightnav.interfaces IDX_*: r, v, c b, c d, srp) with
    the snapshot's position-clock covariance scaled by c, the a-priori velocity, drift and SRP
    scale as given; with a good clock the clock variance is (c clock_sigma_s)^2."""
    n, period, phase, sig, r0, p0r, b0, sb = _case(3, 5, True, 1.5e5)
    sol = SnapshotSolver(gate_probability=P_GATE).solve(
        n, period, phase, sig, r0, p0r, estimate_clock=True, clock_offset_s=b0, clock_sigma_s=sb)
    assert sol.status == SnapshotStatus.OK
    v, pv = np.array([1e3, -2e3, 3e3]), np.diag([4.0, 9.0, 16.0])
    st, x, p = nav_state_from_snapshot(sol, v, pv, clock_drift=2e-12, clock_drift_sigma=3e-11,
                                       srp_scale=1.1, srp_scale_sigma=0.2)
    assert st == SnapshotStatus.OK
    assert x[:3].tolist() == sol.position_m.tolist() and x[3:6].tolist() == v.tolist()
    assert x[6] == C_MPS * sol.clock_offset_s and x[7] == C_MPS * 2e-12 and x[8] == 1.1
    assert np.array_equal(p[:3, :3], 0.5 * (sol.covariance[:3, :3] + sol.covariance[:3, :3].T))
    assert np.array_equal(p[3:6, 3:6], pv)
    assert np.allclose(p[:3, 6], C_MPS * sol.covariance[:3, 3], rtol=1e-12)
    assert p[6, 6] == pytest.approx(C_MPS ** 2 * sol.covariance[3, 3], rel=1e-12)
    assert p[7, 7] == pytest.approx((C_MPS * 3e-11) ** 2, rel=1e-12) and p[8, 8] == pytest.approx(0.04)
    assert np.all(p[3:6, [0, 1, 2, 6, 7, 8]] == 0.0) and np.array_equal(p, p.T)
    # a good clock: no snapshot clock variance, the given sigma instead
    n, period, phase, sig, r0, p0r, b0, sb = _case(1, 5, False, 2e5)
    sol = SnapshotSolver(gate_probability=P_GATE).solve(
        n, period, phase, sig, r0, p0r, estimate_clock=False, clock_offset_s=b0)
    assert sol.status == SnapshotStatus.OK
    st, x, p = nav_state_from_snapshot(sol, v, pv, clock_sigma_s=1e-6)
    assert st == SnapshotStatus.OK and x[6] == C_MPS * b0
    assert p[6, 6] == pytest.approx((C_MPS * 1e-6) ** 2, rel=1e-12)
    assert np.all(p[:3, 6] == 0.0)
    assert p[7, 7] == pytest.approx((C_MPS * 1e-11) ** 2, rel=1e-12)     # the defaults
    assert x[7] == 0.0 and x[8] == 1.0 and p[8, 8] == pytest.approx(0.01)
