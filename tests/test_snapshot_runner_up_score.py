"""The snapshot solution's runner-up score is the second-best consistent candidate's score.

Reference: SnapshotSolution's documented attributes: chi2 and prior_distance2 of the returned
(best: smallest chi2 + prior_distance2) solution, and runner_up_score, "chi2 + prior_distance2
of the second-best consistent candidate (inf if none)": so it is never below the best's score,
finite when more than one candidate is consistent and inf when only one is. Written for seed
7's survivor snapshot.py:313 (the replaced best's index taken for its score).
"""

import numpy as np

from test_snapshot_input_guards import _solve_args
from test_snapshot_solver import N_ALL, PERIODS_S, _measure, _random_state

from flightnav.snapshot import SnapshotSolver
from flightnav.status import SnapshotStatus


def test_with_several_consistent_candidates_the_runner_up_scores_no_better_than_the_best():
    rng = np.random.default_rng(6)
    idx = np.arange(3)
    r = _random_state(rng)
    phase, sig = _measure(rng, idx, r, 0.0, 100.0)
    sol = SnapshotSolver().solve(N_ALL[idx], PERIODS_S[idx], phase, sig, r + 2e5,
                                 np.eye(3) * (1000e3) ** 2, estimate_clock=False)
    assert sol.n_consistent > 1
    assert np.isfinite(sol.runner_up_score)
    assert sol.runner_up_score >= sol.chi2 + sol.prior_distance2 >= 0.0


def test_with_one_consistent_candidate_the_runner_up_score_is_inf():
    sol = SnapshotSolver().solve(**_solve_args())
    assert sol.status == SnapshotStatus.OK
    assert sol.n_consistent == 1 and sol.runner_up_score == np.inf
