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


def blob_with_model(load_doc, n=3) -> bytes:
    """The checkpoint of a navigator holding a current timing model (the catalogue's .par of
    its first pulsar, uplinked at cycle 0 through the model codec) and stepped `n` cycles."""
    from pathlib import Path

    from ephemeris.constants import DAY_S
    from flightnav import interfaces as itf
    from flightnav.model_codec import model_from_text

    nav = make_navigator(load_doc)
    name = nav.pulsar_names[0]
    par = Path(__file__).parents[1] / "ephemeris" / "data" / "pulsars" / f"{name}.par"
    t0 = nav.grid_epoch(0)
    up = itf.TimingModelUpload(pulsar=name, model=model_from_text(par.read_text()),
                               fit_epoch=t0, valid_from=t0, valid_until=t0 + 90 * DAY_S)
    assert nav.uplink(up) == 0
    for _ in range(n):
        nav.step(NoEvents())
    return nav.checkpoint()
