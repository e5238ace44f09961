"""Hostile inputs, checkpoints (2): impossible contents behind a valid CRC that the review found
still restored: the timing table shorter than the flight's (a "short model": restored, then an
IndexError in 19 of the next 200 cycles), `last_fault` an object instead of the fault text, and
a covariance P = 1e300 I or 1e-300 I (restored; 1e300 overflowed H P H^T).

Each case edits one value of a real checkpoint's JSON payload (a navigator holding the
catalogue's timing model of its pulsar) and reseals it with a valid header and CRC32
(tests/checkpoint_edits.py: struct and binascii, the layout of docs/interfaces.md). Where each
expectation comes from:
- the table holds one entry per pulsar and `pending_capacity` slots each (the flight's own
  fixed tables: a shorter list leaves a pulsar without an entry, a one-element list would
  broadcast to all); a model text sits exactly where the table marks a model; a text that
  TimingModel refuses is no model; where an upload stated a covariance, f0_hz is the model's
  own F0 (the table copies it from the model);
- `last_fault` is the text "Type: message" the executive writes;
- P's sigmas: position 1 mm .. 1000 AU, velocity 1 nm/s .. 618 km/s (physical: the best dwell
  TOA of any X-ray pulsar gives c x 10 ns = 3 m; a sigma wider than the region any state may
  occupy is no estimate); 1e300 and 1e-300 lie far outside;
- valid: nis NaN (no measurement yet, a state every run starts in), a suspect mark REJECTIONS
  (2, written by the flight after a run of gate rejections: refused before this change, a cold
  start for a valid state), P scaled by 1e4 (sigmas x 100, a long coast).
"""

from __future__ import annotations

import numpy as np
import pytest

from flightnav.status import CheckpointStatus, SuspectReason
from sim.ground.flight_load import make_navigator
from conftest import NoEvents  # the suite's event source that delivers nothing

from checkpoint_edits import blob_with_model, edited


def _p_times(f):
    def edit(s):
        n = int(round(len(s["P"]) ** 0.5))
        s["P"] = (np.eye(n) * f).reshape(-1).tolist()
    return edit


def _sigma_pos(sigma_m):
    def edit(s):
        n = int(round(len(s["P"]) ** 0.5))
        P = np.array(s["P"]).reshape(n, n)
        P[0:3, :] = 0.0
        P[:, 0:3] = 0.0
        P[0:3, 0:3] = np.eye(3) * sigma_m ** 2
        s["P"] = P.reshape(-1).tolist()
    return edit


def _timing(key, value):
    def edit(s):
        s["timing"][key] = value
    return edit


def _truncated_model(n_lines):
    def edit(s):
        text = s["timing"]["model"][0]
        s["timing"]["model"][0] = "\n".join(text.splitlines()[:n_lines]) + "\n"
    return edit


def _stated_f0(factor):
    """The upload marked as carrying a covariance (zero C), with f0_hz the model's F0 x factor."""
    from flightnav.model_codec import model_from_text

    def edit(s):
        tm = s["timing"]
        tm["has_cov"][0] = True
        tm["f0_hz"][0] = float(model_from_text(tm["model"][0]).f0_hz) * factor
    return edit


REFUSED = {
    "model_list_short": _timing("model", []),               # the review's "short model"
    "has_model_list_short": _timing("has_model", []),
    "p_used_one_slot": lambda s: s["timing"].update(p_used=[[False]]),   # would broadcast
    "model_marked_but_missing": lambda s: s["timing"]["model"].__setitem__(0, None),
    "model_text_unparsable": _truncated_model(10),          # cut before F0/PEPOCH
    "stated_f0_not_the_models": _stated_f0(1.0 + 1e-9),
    "monitor_in_run_short": lambda s: s["monitor"].update(in_run=[]),
    "last_fault_object": lambda s: s.update(last_fault={"a": [1, 2]}),
    "P_1e300": _p_times(1e300),
    "P_1e-300": _p_times(1e-300),
    "position_sigma_0.1_mm": _sigma_pos(1e-4),
    "position_sigma_2000_AU": _sigma_pos(2000 * 1.496e11),
}


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_impossible_contents_are_bad_contents(short_load_doc, name):
    blob = edited(blob_with_model(short_load_doc), REFUSED[name])
    fresh = make_navigator(short_load_doc)
    x0, P0 = fresh.ekf.x.copy(), fresh.ekf.P.copy()
    assert fresh.restore(blob) == CheckpointStatus.BAD_CONTENTS        # not OK, not raised
    assert fresh.n_restores == 0 and fresh.k == 0 and fresh.timing.model == [None]
    assert np.array_equal(fresh.ekf.x, x0) and np.array_equal(fresh.ekf.P, P0)


VALID = {
    "unedited": lambda s: None,
    "nis_nan": lambda s: s.update(nis=float("nan")),
    "suspect_rejections": lambda s: s["timing"]["suspect"].__setitem__(
        0, int(SuspectReason.REJECTIONS)),
    "P_sigmas_x100": lambda s: s.update(P=[1e4 * v for v in s["P"]]),
    "stated_f0_the_models": _stated_f0(1.0),
}


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_contents_are_restored_and_fly(short_load_doc, name):
    blob = edited(blob_with_model(short_load_doc), VALID[name])
    nav = make_navigator(short_load_doc)                  # strict in the suite: a fault raises
    assert nav.restore(blob) == CheckpointStatus.OK
    assert nav.timing.has_model[0] and nav.timing.model[0] is not None
    for _ in range(20):
        rec = nav.step(NoEvents())
    assert np.all(np.isfinite(rec["x"])) and nav.n_internal_faults == 0
