"""Checkpoints for the tests that feed the restore impossible contents behind a valid CRC."""

import binascii
import json
import struct

from sim.ground.flight_load import make_navigator
from conftest import NoEvents  # the suite's event source that delivers nothing

HEADER = struct.Struct(">4sHHIII")     # flightnav.checkpoint's header layout


def stepped_blob(load_doc, n=3) -> bytes:
    """The checkpoint of a navigator stepped `n` cycles with no events."""
    nav = make_navigator(load_doc)
    for _ in range(n):
        nav.step(NoEvents())
    return nav.checkpoint()


def edited(blob: bytes, edit) -> bytes:
    """`blob` with its JSON payload passed through `edit` and resealed with a valid CRC."""
    magic, version, n_f, length, p_crc, c_crc = HEADER.unpack_from(blob, 0)
    state = json.loads(blob[HEADER.size:HEADER.size + length])
    edit(state)
    payload = json.dumps(state).encode()
    body = HEADER.pack(magic, version, n_f, len(payload), p_crc, c_crc) + payload
    return body + struct.pack(">I", binascii.crc32(body) & 0xFFFFFFFF)
