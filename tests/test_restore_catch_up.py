"""Navigator.restore(blob, k_now): a checkpoint carried to the cycle the reset ended, and the
refusal of a checkpoint from after that cycle.

References: the docstrings of `Navigator.restore` and `checkpoint.catch_up`: the restored
navigator is carried from its checkpoint cycle to `k_now` by prediction only, cycle by cycle with
flight's process noise (the interval's events were never seen), so its state equals that of the
uninterrupted navigator run over the same cycles with no events (prediction only too; equal to
rounding, as tests/test_flight_reset.py explains); "a checkpoint from after cycle `not_after` (or
`k_now`) ... is BAD_CONTENTS", and the host then cold-starts (the navigator is left as built).
"""

from __future__ import annotations

import numpy as np

from flightnav.status import CheckpointStatus, RecordFlag
from sim.ground.flight_load import make_navigator
from conftest import NoEvents


def _stepped(doc, n):
    nav = make_navigator(doc)
    src = NoEvents()
    for _ in range(n):
        nav.step(src)
    return nav


def test_a_restore_carried_to_k_now_is_the_uninterrupted_prediction(short_load_doc):
    a = _stepped(short_load_doc, 7)
    blob = a.checkpoint()
    b = make_navigator(short_load_doc)
    assert b.restore(blob, k_now=12) == CheckpointStatus.OK
    assert b.k == b.k_state == 12 and b.n_restores == 1
    assert b.last_restore_status == CheckpointStatus.OK
    src = NoEvents()
    for _ in range(5):
        a.step(src)
    assert a.k == 12
    np.testing.assert_allclose(b.ekf.x, a.ekf.x, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(b.ekf.P, a.ekf.P, rtol=1e-9, atol=1e-12 * np.abs(a.ekf.P).max())
    # not the checkpoint's own state: the five cycles' prediction happened
    assert not np.array_equal(b.ekf.x, _stepped(short_load_doc, 7).ekf.x)
    rb = b.step(src)
    assert rb["cycle"] == 12 and int(rb["status"]) & RecordFlag.RESTORED
    assert not int(a.step(src)["status"]) & RecordFlag.RESTORED


def test_a_checkpoint_from_after_the_limit_is_bad_contents(short_load_doc):
    blob = _stepped(short_load_doc, 7).checkpoint()
    fresh = make_navigator(short_load_doc)
    for kw in ({"k_now": 5}, {"k_now": 20, "not_after": 6}):
        b = make_navigator(short_load_doc)
        assert b.restore(blob, **kw) == CheckpointStatus.BAD_CONTENTS
        assert b.last_restore_status == CheckpointStatus.BAD_CONTENTS and b.n_restores == 0
        assert b.k == 0 and np.array_equal(b.ekf.x, fresh.ekf.x)
    # at the limit itself it is accepted (a checkpoint of cycle 7 restored at 7 or later)
    for kw in ({"k_now": 7}, {"k_now": 3, "not_after": 7}):
        b = make_navigator(short_load_doc)
        assert b.restore(blob, **kw) == CheckpointStatus.OK
