"""Hostile inputs, checkpoints: contents behind a valid CRC are checked before they are flown.

A CRC says the bytes are the ones written, not that they can be flown: the review restored a
checkpoint with cycle k = -5 and a good CRC (2.46e6 km RMS after, exit 0). Each case here takes
a real checkpoint of a stepped navigator, changes one value of its JSON payload and reseals it
with a fresh header length and CRC32 (tests/checkpoint_edits.py, struct and binascii: the layout of
docs/interfaces.md, not our encoder); the navigator must answer CheckpointStatus.BAD_CONTENTS,
keep its fresh state, and the host then cold-starts. Truth: what each value means (a cycle
cannot be negative or after now, a covariance is symmetric positive definite by definition,
counters count).
"""

from __future__ import annotations


import numpy as np
import pytest

from flightnav.reset_restore import restart_navigator
from flightnav.status import CheckpointStatus
from sim.ground.flight_load import make_navigator

from checkpoint_edits import edited, stepped_blob




def _set(key, value):
    def edit(s):
        s[key] = value
    return edit


def _p_edit(fn):
    def edit(s):
        n = int(round(len(s["P"]) ** 0.5))
        P = np.array(s["P"]).reshape(n, n)
        s["P"] = fn(P).reshape(-1).tolist()
    return edit


def _asymmetric(P):
    P = P.copy()
    P[0, 1] += 1e-3 * P[0, 0]
    return P


def _indefinite(P):
    P = P.copy()
    P[0, 0] = -P[0, 0]
    return P


def _nan_x(s):
    s["x"][0] = float("nan")


@pytest.mark.parametrize("edit", [
    _set("k", -5),                          # the review's case
    _set("k_state", 99),                    # a state epoch after the cycle counter
    _set("n_accepted", -1),
    _set("n_dwells", 2.5),
    _set("t_last_accept_s", 1e30),          # an acceptance after the state epoch
    _set("tdb_minus_tau_s", float("inf")),
    _nan_x,
    _p_edit(_asymmetric),
    _p_edit(_indefinite),
    _p_edit(lambda P: P * 0.0),
], ids=["k-5", "k_state_after_k", "negative_counter", "fractional_counter", "accept_future",
        "tdb_tau_inf", "x_nan", "P_asymmetric", "P_indefinite", "P_zero"])
def test_impossible_contents_behind_a_valid_crc_are_refused(short_load_doc, edit):
    blob = edited(stepped_blob(short_load_doc), edit)
    fresh = make_navigator(short_load_doc)
    x0, P0 = fresh.ekf.x.copy(), fresh.ekf.P.copy()
    assert fresh.restore(blob) == CheckpointStatus.BAD_CONTENTS
    assert fresh.n_restores == 0 and fresh.k == 0
    assert np.array_equal(fresh.ekf.x, x0) and np.array_equal(fresh.ekf.P, P0)


def test_the_unedited_reseal_is_restored(short_load_doc):
    # the control: the same resealing with no change restores (so the cases above see the edit)
    blob = edited(stepped_blob(short_load_doc), lambda s: None)
    assert make_navigator(short_load_doc).restore(blob) == CheckpointStatus.OK


def test_a_checkpoint_from_after_now_is_refused_and_the_host_cold_starts(short_load_doc):
    blob = stepped_blob(short_load_doc, 6)                    # written at cycle 6
    fresh = make_navigator(short_load_doc)
    n = fresh.n_state                                          # the uplinked (navigation) state
    ground = lambda k: (fresh.ekf.x[:n].copy(), fresh.ekf.P[:n, :n].copy(), 0.0)  # noqa: E731
    nav, status, k_ck, _ = restart_navigator(lambda: make_navigator(short_load_doc), blob, 4,
                                             [], ground, 0)
    assert status == CheckpointStatus.BAD_CONTENTS and k_ck == -1
    assert nav.n_cold_starts == 1 and nav.k == 4
    nav, status, k_ck, _ = restart_navigator(lambda: make_navigator(short_load_doc), blob, 8,
                                             [], ground, 0)
    assert status == CheckpointStatus.OK and k_ck == 6 and nav.k == 8
