"""Checkpoint blobs whose CRC is good but whose header or payload is not what the reading
navigator can take: each its own CheckpointStatus, the navigator left as built.

Reference: the blob layout of flightnav/checkpoint.py as tests/test_flight_reset.py reads it
(big-endian header: magic 'XNCK', version u16, n_filter u16, payload length u32, pulsar-set CRC
u32, config CRC u32; the JSON payload; the standard CRC-32 of all before it, by binascii.crc32
here) and the status meanings documented in flightnav/status.py: BAD_LENGTH (the header's
length disagrees with the blob), WRONG_CONFIG (another filter-state size or configuration),
BAD_PAYLOAD (the payload does not decode to a state object), TOO_SHORT (not even bytes).
"""

from __future__ import annotations

import binascii
import json
import struct

import numpy as np
import pytest

from flightnav.status import CheckpointStatus
from sim.ground.flight_load import make_navigator
from conftest import NoEvents

HEAD = struct.Struct(">4sHHIII")


def _parts(doc):
    nav = make_navigator(doc)
    for _ in range(3):
        nav.step(NoEvents())
    blob = nav.checkpoint()
    fields = list(HEAD.unpack_from(blob, 0))
    payload = blob[HEAD.size:-4]
    assert fields[3] == len(payload)
    return fields, payload


def _seal(fields, payload):
    body = HEAD.pack(*fields) + payload
    return body + struct.pack(">I", binascii.crc32(body) & 0xFFFFFFFF)


def _refused(doc, blob, status):
    nav = make_navigator(doc)
    x0 = nav.ekf.x.copy()
    assert nav.restore(blob) == status
    assert nav.last_restore_status == status and nav.n_restores == 0
    assert nav.k == 0 and np.array_equal(nav.ekf.x, x0)


def test_a_resealed_original_is_accepted(short_load_doc):
    fields, payload = _parts(short_load_doc)
    assert make_navigator(short_load_doc).restore(_seal(fields, payload)) == CheckpointStatus.OK


@pytest.mark.parametrize("delta", [-1, 1, 1000])
def test_a_length_that_disagrees_with_the_blob_is_bad_length(short_load_doc, delta):
    fields, payload = _parts(short_load_doc)
    fields[3] += delta
    _refused(short_load_doc, _seal(fields, payload), CheckpointStatus.BAD_LENGTH)


@pytest.mark.parametrize("dn", [-1, 1])
def test_another_filter_size_or_configuration_is_wrong_config(short_load_doc, dn):
    fields, payload = _parts(short_load_doc)
    other = list(fields)
    other[2] += dn                                 # n_filter, smaller or larger
    _refused(short_load_doc, _seal(other, payload), CheckpointStatus.WRONG_CONFIG)
    other = list(fields)
    other[5] ^= 1                                  # the configuration's CRC
    _refused(short_load_doc, _seal(other, payload), CheckpointStatus.WRONG_CONFIG)
    other = list(fields)
    other[4] ^= 1                                  # the pulsar set's CRC
    _refused(short_load_doc, _seal(other, payload), CheckpointStatus.WRONG_PULSARS)
    other[5] ^= 1                                  # both wrong: the pulsar set is checked first
    _refused(short_load_doc, _seal(other, payload), CheckpointStatus.WRONG_PULSARS)


@pytest.mark.parametrize("payload", [b"\xff\xfe not utf-8", b"{not json", b"[1, 2, 3]",
                                     b"\"a string\"", b"42", b"null"])
def test_a_payload_that_is_no_state_object_is_bad_payload(short_load_doc, payload):
    fields, _ = _parts(short_load_doc)
    fields[3] = len(payload)
    _refused(short_load_doc, _seal(fields, payload), CheckpointStatus.BAD_PAYLOAD)


def test_an_object_without_the_state_is_not_ok_and_not_bytes_is_too_short(short_load_doc):
    fields, _ = _parts(short_load_doc)
    payload = json.dumps({"k": 3}).encode()
    fields[3] = len(payload)
    nav = make_navigator(short_load_doc)
    # a JSON object that decodes is a payload; what it lacks is contents
    assert nav.restore(_seal(fields, payload)) == CheckpointStatus.BAD_CONTENTS
    assert nav.n_restores == 0 and nav.k == 0
    for junk in (None, 3.5, object()):
        _refused(short_load_doc, junk, CheckpointStatus.TOO_SHORT)
