"""Snapshot absolute navigation: NEES consistency and integer-cycle ambiguity resolution."""

import numpy as np
import pytest
from scipy.stats import chi2

from ephemeris.constants import AU_M, C_MPS
from flightnav.snapshot import SnapshotSolver
from flightnav.status import SnapshotStatus
from test_dop_geometry import _vectors

NAMES = ("B1937+21", "B1821-24", "J0437-4715", "J1012+5307", "B0531+21")
PERIODS_S = np.array([0.00155780, 0.00305432, 0.00575745, 0.00525575, 0.03339])
N_ALL = _vectors(NAMES)


def _measure(rng, idx, r_m, clock_s, sigma_m):
    """Phases (cycles) of the first-order model lambda (N + phi) = n.r - c b, plus noise."""
    lam = C_MPS * PERIODS_S[idx]
    rho = N_ALL[idx] @ r_m - C_MPS * clock_s + rng.standard_normal(len(idx)) * sigma_m
    return rho / lam, sigma_m / lam


def _random_state(rng):
    r = rng.standard_normal(3)
    return r * rng.uniform(0.5, 30.0) * AU_M / np.linalg.norm(r)


def _nees_run(seed, idx, estimate_clock, prior_sigma_m, sigma_m, trials):
    rng = np.random.default_rng(seed)
    solver = SnapshotSolver()
    idx = np.asarray(idx)
    nees, statuses = [], []
    for _ in range(trials):
        r = _random_state(rng)
        clock = 2e-4 * rng.standard_normal() if estimate_clock else 0.0
        phase, sig = _measure(rng, idx, r, clock, sigma_m)
        r0 = r + rng.standard_normal(3) * prior_sigma_m
        sol = solver.solve(N_ALL[idx], PERIODS_S[idx], phase, sig, r0,
                           np.eye(3) * prior_sigma_m ** 2, estimate_clock=estimate_clock,
                           clock_offset_s=0.0, clock_sigma_s=1e-3)
        statuses.append(sol.status)
        if estimate_clock:
            err = np.concatenate([sol.position_m - r, [sol.clock_offset_s - clock]])
            cov = sol.covariance
        else:
            err, cov = sol.position_m - r, sol.covariance[:3, :3]
        nees.append(float(err @ np.linalg.solve(cov, err)))
    return np.array(statuses), np.array(nees)


def _nees_bounds(n_dof, trials):
    return (chi2.ppf(0.025, n_dof * trials) / trials, chi2.ppf(0.975, n_dof * trials) / trials)


@pytest.mark.parametrize("idx, clock, prior_sigma_m, sigma_m", [
    ((0, 1, 2), False, 20e3, 300.0),                  # 3 pulsars, good clock
    ((0, 1, 2, 3), True, 20e3, 300.0),                # 4 pulsars, clock offset estimated
    ((0, 1, 2, 3, 4), False, 1500e3, 100.0),          # prior error > 3 B1937+21 wavelengths
])
def test_nees_is_chi_square_over_1000_random_states(idx, clock, prior_sigma_m, sigma_m):
    trials = 1000
    statuses, nees = _nees_run(11, idx, clock, prior_sigma_m, sigma_m, trials)
    assert np.all(statuses == SnapshotStatus.OK)
    lo, hi = _nees_bounds(4 if clock else 3, trials)      # docs/physics.md section 8
    assert lo <= nees.mean() <= hi, (nees.mean(), lo, hi)


def test_resolves_cycles_for_prior_errors_of_several_wavelengths():
    """A-priori error 3000 km per axis (6.4 B1937+21 wavelengths, 0.3 Crab wavelengths) with
    five pulsars and a good clock: the redundant pulsars pick the one consistent integer vector."""
    rng = np.random.default_rng(5)
    solver = SnapshotSolver()
    idx = np.arange(5)
    for _ in range(50):
        r = _random_state(rng)
        phase, sig = _measure(rng, idx, r, 0.0, 100.0)
        r0 = r + rng.standard_normal(3) * 3000e3
        sol = solver.solve(N_ALL, PERIODS_S, phase, sig, r0, np.eye(3) * 3000e3 ** 2,
                           estimate_clock=False)
        assert sol.status == SnapshotStatus.OK
        assert sol.n_searched > 100                        # a real search, not a lucky prior
        assert np.linalg.norm(sol.position_m - r) < 5 * np.sqrt(np.trace(sol.covariance[:3, :3]))
        lam = C_MPS * PERIODS_S
        true_cycles = np.floor((N_ALL @ r) / lam).astype(np.int64)
        # the solver's integer matches the truth's up to the noise straddling a cycle boundary
        assert np.all(np.abs(sol.cycles - true_cycles) <= 1)


def test_three_pulsars_with_a_wide_prior_are_reported_ambiguous():
    """Without a redundant pulsar only the prior separates the candidate lattice points."""
    rng = np.random.default_rng(6)
    idx = np.arange(3)
    r = _random_state(rng)
    phase, sig = _measure(rng, idx, r, 0.0, 100.0)
    sol = SnapshotSolver().solve(N_ALL[idx], PERIODS_S[idx], phase, sig, r + 2e5,
                                 np.eye(3) * (1000e3) ** 2, estimate_clock=False)
    assert sol.status == SnapshotStatus.AMBIGUOUS
    assert sol.n_consistent > 1 and np.isfinite(sol.runner_up_score)


def test_inconsistent_phases_give_no_solution_and_huge_searches_are_refused():
    rng = np.random.default_rng(7)
    idx = np.arange(5)
    r = _random_state(rng)
    phase, sig = _measure(rng, idx, r, 0.0, 100.0)
    phase[0] += 0.4                                    # one pulsar 0.4 cycles off: 186 km
    sol = SnapshotSolver().solve(N_ALL, PERIODS_S, phase, sig, r, np.eye(3) * 30e3 ** 2,
                                 estimate_clock=False)
    assert sol.status == SnapshotStatus.NO_SOLUTION
    small = SnapshotSolver(max_candidates=1000)
    sol = small.solve(N_ALL[:4], PERIODS_S[:4], phase[:4], sig[:4], r, np.eye(3) * (1e5 * 1e3) ** 2,
                      estimate_clock=True, clock_sigma_s=1.0)
    assert sol.status == SnapshotStatus.SEARCH_TOO_LARGE


def test_bad_input_is_a_status():
    solver = SnapshotSolver()
    assert solver.solve(N_ALL[:2], PERIODS_S[:2], [0.1, 0.2], [0.01, 0.01], np.zeros(3),
                        np.eye(3), estimate_clock=False).status == SnapshotStatus.BAD_INPUT
    assert solver.solve(N_ALL[:3], PERIODS_S[:3], [0.1, np.nan, 0.2], [0.01] * 3, np.zeros(3),
                        np.eye(3), estimate_clock=False).status == SnapshotStatus.BAD_INPUT
    assert solver.solve(N_ALL[:3], PERIODS_S[:3], [0.1, 0.1, 0.2], [0.01] * 3, np.zeros(3),
                        np.eye(3), estimate_clock=True).status == SnapshotStatus.BAD_INPUT


def test_snapshot_starts_the_navigator_state_without_a_ground_fix():
    from flightnav.interfaces import IDX_CLOCK_BIAS, IDX_R
    from flightnav.snapshot import nav_state_from_snapshot

    rng = np.random.default_rng(8)
    idx = np.arange(4)
    r = _random_state(rng)
    phase, sig = _measure(rng, idx, r, 1e-4, 300.0)
    sol = SnapshotSolver().solve(N_ALL[:4], PERIODS_S[:4], phase, sig, r + 5e3,
                                 np.eye(3) * 2e4 ** 2,
                                 estimate_clock=True, clock_sigma_s=3e-4)
    assert sol.status == SnapshotStatus.OK
    status, x, p = nav_state_from_snapshot(sol, np.zeros(3), np.eye(3) * 10.0 ** 2)
    assert status == SnapshotStatus.OK
    assert np.array_equal(x[IDX_R], sol.position_m)
    assert x[IDX_CLOCK_BIAS] == pytest.approx(C_MPS * sol.clock_offset_s)
    assert p[IDX_CLOCK_BIAS, IDX_CLOCK_BIAS] == pytest.approx(C_MPS ** 2 * sol.covariance[3, 3])
    np.linalg.cholesky(p)
    assert np.allclose(p, p.T)
    bad = SnapshotSolver().solve(N_ALL[:3], PERIODS_S[:3], phase[:3], sig[:3], r, np.eye(3),
                                 estimate_clock=True)
    assert nav_state_from_snapshot(bad, np.zeros(3), np.eye(3))[0] == SnapshotStatus.BAD_INPUT


def test_paper_noise_levels_resolve_or_say_ambiguous_but_never_pick_wrongly():
    """Range noise of the paper's Table 1 at Tobs = 5e4 s (1.2, 2.8, 16, 23, 0.7 km), five pulsars,
    good clock: a 300 km a-priori error (search +-1500 km, over 3 B1937+21 wavelengths) resolves;
    at 1000 km most snapshots are ambiguous, and an OK status is never a wrong integer vector."""
    rng = np.random.default_rng(9)
    solver = SnapshotSolver()
    sigma = np.array([1.2, 2.8, 16, 23, 0.7]) * 1e3
    lam = C_MPS * PERIODS_S
    for prior, min_ok in ((300e3, 1.0), (1000e3, 0.0)):
        statuses = []
        for _ in range(100):
            r = _random_state(rng)
            rho = N_ALL @ r + rng.standard_normal(5) * sigma
            sol = solver.solve(N_ALL, PERIODS_S, rho / lam, sigma / lam,
                               r + rng.standard_normal(3) * prior, np.eye(3) * prior ** 2,
                               estimate_clock=False)
            statuses.append(sol.status)
            if sol.status == SnapshotStatus.OK:
                err = sol.position_m - r
                assert err @ np.linalg.solve(sol.covariance[:3, :3], err) < 30.0
        statuses = np.array(statuses)
        assert np.mean(statuses == SnapshotStatus.OK) >= min_ok
        if prior == 1000e3:
            assert np.mean(statuses == SnapshotStatus.AMBIGUOUS) > 0.5


@pytest.mark.parametrize("short", ["periods", "phases", "sigmas"])
def test_one_per_pulsar_array_of_the_wrong_length_is_bad_input(short):
    # reference: the solve's contract (docs: per-pulsar arrays of the unit vectors' length;
    # anything else is a BAD_INPUT status, never an exception), each array shortened alone
    args = {"periods": PERIODS_S[:4], "phases": [0.1, 0.2, 0.3, 0.4], "sigmas": [0.01] * 4}
    args[short] = list(args[short])[:3]
    sol = SnapshotSolver().solve(N_ALL[:4], args["periods"], args["phases"], args["sigmas"],
                                 np.zeros(3), np.eye(3), estimate_clock=False)
    assert sol.status == SnapshotStatus.BAD_INPUT
