"""Uplinked manoeuvre commands and the load document's initial estimate through their JSON.

Truth: JSON's own round trip of Python floats (repr, shortest exact) and the state vector's
documented type (float64 values: `docs/interfaces.md`, load document).
"""

import json

import numpy as np
import pytest

from flightnav import config as fc
from flightnav.interfaces import Command
from flightnav.load import decode_uplink, encode_uplink, load_document
from flightnav.status import CommandKind


def test_manoeuvre_command_keeps_its_delta_v_and_epoch_bit_for_bit():
    item = Command(kind=int(CommandKind.MANOEUVRE), dv_mps=(0.0123, -2.5e-3, 7.0e-4),
                   epoch_s=8.123456789e8 + 0.25)
    kind, text = encode_uplink(item)
    assert json.loads(text)["dv_mps"] == [0.0123, -2.5e-3, 7.0e-4]
    back = decode_uplink(kind, text)
    assert back.dv_mps == item.dv_mps and back.epoch_s == item.epoch_s and back == item


def test_load_document_holds_float_states_even_from_integer_input():
    """An initial estimate given as integers (a hand-written x0) is written as floats: decoded,
    the state is a float64 array, which the filter updates in place (an integer array would
    truncate every update)."""
    x0 = [150_000_000_000, -2, 3, 0, 30_000, 0, 0, 0, 1]
    doc = json.loads(json.dumps(load_document(fc.NavigatorConfig(), x0, np.eye(9, dtype=int))))
    assert all(isinstance(v, float) for v in doc["x0"])
    assert all(isinstance(v, float) for row in doc["P0"] for v in row)
    assert np.array(doc["x0"]).dtype == np.float64


@pytest.mark.parametrize("bad", [[10 ** 30, 0.5], [1.5, 0.0], [0, 1.0], [0, -0.1], [0], "x",
                                 [True, 0.0]])
def test_an_epoch_that_is_not_one_is_a_load_error_naming_the_key(bad):
    # a recording whose CONFIG t0 was [1e30, 0.5] (valid checksums) raised OverflowError
    from flightnav.load import LoadError, time_from_json

    with pytest.raises(LoadError, match=r"config\.t0 = .* is not an epoch"):
        time_from_json(bad, "config.t0")
