"""`choose_next`'s input guards one bad input at a time; `advance_holdoff` and
`observability_mask` at their boundaries.

Reference: `choose_next`'s documented shapes (P (n, n) or (n_dwell, n, n), H (n_pulsar, n),
R (n_pulsar, n_dwell) variances, observable (n_pulsar, n_dwell), dwells_since_observed
(n_pulsar,), max_holdoff >= 1) and ScheduleStatus.BAD_INPUT for anything else; a variance must
be finite and > 0. `advance_holdoff`: "its counter 0, every other one + 1";
`observability_mask`: excluded when cos "exceeds" the limit, valid "to the dwell end".
The good case's choice is checked by brute force: trace of the position block of the Kalman
posterior P - P h' h P / (h P h' + r) (hand derivation), smallest wins.
"""

import numpy as np
import pytest

from flightnav.information_gain import (ScheduleStatus, advance_holdoff, choose_next,
                                        observability_mask)

N, NP, ND = 4, 3, 2


def _good():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(N, N))
    return dict(P=A @ A.T + np.eye(N), H=rng.normal(size=(NP, N)),
                R=rng.uniform(0.5, 2.0, size=(NP, ND)), observable=np.ones((NP, ND), bool),
                dwells_since_observed=np.zeros(NP, int), max_holdoff=5)


def _spoil(args, case):
    if case == "H_1d":
        args["H"] = args["H"][0]
    elif case == "R_1d":
        args["R"] = args["R"][:, 0]
    elif case == "R_rows":
        args["R"] = args["R"][:-1]
    elif case == "P_shape":
        args["P"] = np.eye(N + 1)
    elif case == "P_per_dwell_count":
        args["P"] = np.stack([args["P"]] * (ND + 1))
    elif case == "obs_shape":
        args["observable"] = np.ones((NP, ND + 1), bool)
    elif case == "since_shape":
        args["dwells_since_observed"] = np.zeros(NP + 1, int)
    elif case == "holdoff_zero":
        args["max_holdoff"] = 0
    elif case == "P_nan":
        args["P"][1, 2] = np.nan
    elif case == "H_inf":
        args["H"][2, 0] = np.inf
    elif case == "R_nan":
        args["R"][1, 1] = np.nan
    elif case == "R_zero":
        args["R"][0, 1] = 0.0
    elif case == "P_negative":
        args["P"] = -args["P"]
    return args


@pytest.mark.parametrize("case", ["H_1d", "R_1d", "R_rows", "P_shape", "P_per_dwell_count",
                                  "obs_shape", "since_shape", "holdoff_zero", "P_nan", "H_inf",
                                  "R_nan", "R_zero", "P_negative"])
def test_each_bad_input_alone_is_bad_input(case):
    got = choose_next(**_spoil(_good(), case))
    assert got.status == ScheduleStatus.BAD_INPUT and got.pulsar == -1


@pytest.mark.parametrize("per_dwell", [False, True])
def test_good_input_with_holdoff_one_chooses_the_brute_force_best(per_dwell):
    args = _good()
    args["max_holdoff"] = 1                     # the documented lower bound is accepted
    if per_dwell:
        args["P"] = np.stack([args["P"], 2.0 * args["P"]])
    got = choose_next(**args)
    assert got.status == ScheduleStatus.OK
    P = np.broadcast_to(args["P"], (ND, N, N))
    after = np.empty((NP, ND))
    for i in range(NP):
        for j in range(ND):
            h = args["H"][i]
            post = P[j] - np.outer(P[j] @ h, h @ P[j]) / (h @ P[j] @ h + args["R"][i, j])
            after[i, j] = np.trace(post[:3, :3])
    assert (got.pulsar, got.dwell) == np.unravel_index(np.argmin(after), after.shape)
    assert got.trace_pos_after == pytest.approx(after.min(), rel=1e-10)


@pytest.mark.parametrize("chosen, expect", [(0, [0, 3, 6]), (2, [1, 3, 0]), (-1, [1, 3, 6]),
                                            (3, [1, 3, 6])])
def test_advance_holdoff_zeroes_only_a_valid_chosen_counter(chosen, expect):
    assert advance_holdoff(np.array([0, 2, 5]), chosen).tolist() == expect


def test_observability_mask_is_inclusive_at_both_boundaries():
    # cos equal to the limit is not "exceeding" it; a model valid exactly to the dwell end is
    # valid to the dwell end
    m = observability_mask([0.5, 0.5 + 1e-12, 0.0], 0.5, [100.0, 1e9, 99.0], 40.0, [60.0, 61.0])
    assert m.tolist() == [[True, False], [False, False], [False, False]]
    assert observability_mask([0.99], None, [1e9], 0.0, [1.0]).tolist() == [[True]]
