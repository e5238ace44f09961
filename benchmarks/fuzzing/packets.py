"""Event packets (`hil_stub.event_packets`), in process: each input one CCSDS event packet,
intact or mutated (a bit flipped, truncated, random bytes, bytes appended), or with its data
field mutated and then resealed (length field and CRC-16 made right again, as a sender with a
bug would send it), through the driver's packet checks (header filter, CRC-16, then the event
decoder) as `hil_stub.driver.PacketReceiver._parse` applies them.

Oracles: for a packet as sent or damaged on the link, the sender knows what it sent; an
accepted packet must decode to exactly those events (bit for bit), else silently_wrong. For a
resealed packet the truth is the wire format itself (docs/interfaces.md, the module docstring
of `hil_stub.event_packets`), decoded here independently with `struct`: a secondary header
(cycle, dwell, first clock, N: >IIqH) then N events of >qfB (the energy compared as its 32 bits); the packet is valid exactly when
its data field is 18 + 13 N octets with 1 <= N <= the link's limit. An accepted resealed packet
must give those N events. The generated events carry distinct flags (a permutation of 0..255),
so a decoder that swaps or copies flags between events is seen. A refused valid packet (intact, bytes appended after it, or a valid
resealed one) is a wrong_refusal. A refusal is a status (no exception).
"""

from __future__ import annotations

import struct

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from flightnav.interfaces import EVENT_DTYPE
from hil_stub import ccsds
from hil_stub.event_packets import (APID_EVENTS, DEFAULT_EVENTS_PER_PACKET, PacketWriter,
                                    decode_events, instrument_link_filter)

OPS = ("intact", "bit flip", "truncated", "random bytes", "bytes appended",
       "resealed: bit flip", "resealed: truncated", "resealed: bytes appended",
       "resealed: N rewritten")
SEC_HDR = struct.Struct(">IIqH")        # the wire format, written out again (not imported)
# the energy as its 32 bits: a float32 NaN's payload changes when Python widens it to a double
EVENT = struct.Struct(">qIB")


def wire_events(data_field: bytes) -> list[tuple] | None:
    """The events the wire format gives for a data field, or None when it is no valid packet."""
    if len(data_field) < SEC_HDR.size:
        return None
    n = SEC_HDR.unpack_from(data_field, 0)[3]
    if not 1 <= n <= DEFAULT_EVENTS_PER_PACKET or len(data_field) != SEC_HDR.size + n * EVENT.size:
        return None
    return [EVENT.unpack_from(data_field, SEC_HDR.size + i * EVENT.size) for i in range(n)]


def same_events(decoded: np.ndarray, want: list[tuple]) -> bool:
    """Bit for bit: clock, the energy's 32 bits, flags (`want` as `wire_events` gives them)."""
    bits = np.ascontiguousarray(decoded["energy_kev"], dtype=np.float32).view(np.uint32)
    return len(decoded) == len(want) and all(
        int(d["clock_ns"]) == c and int(b) == e and int(d["flags"]) == f
        for d, b, (c, e, f) in zip(decoded, bits, want))


def resealed(good: bytes, op: int, rng) -> bytes:
    data = bytearray(good[ccsds.PRIMARY_HEADER_LEN:-ccsds.PEC_LEN])
    if op == 5:
        data[rng.integers(len(data))] ^= 1 << int(rng.integers(8))
    elif op == 6:
        data = data[:rng.integers(1, len(data))]
    elif op == 7:
        data += bytes(rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8))
    else:
        n = int(rng.choice([0, 1, 2, 255, 256, 257, 4096, 65535, int(rng.integers(65536))]))
        struct.pack_into(">H", data, 16, n)
    return ccsds.build_packet(APID_EVENTS, 0, bytes(data))


def fuzz_packets(n: int, rng, decoder=decode_events) -> Tally:
    hdr, pec = struct.Struct(">HHH"), struct.Struct(">H")
    filt, writer = instrument_link_filter(), PacketWriter()
    tally, buf = Tally(), np.zeros(4096, dtype=EVENT_DTYPE)
    for k in range(n):
        ev = np.zeros(int(rng.integers(1, 64)), dtype=EVENT_DTYPE)
        ev["clock_ns"] = np.sort(rng.integers(0, 2**62, len(ev)))
        ev["energy_kev"] = rng.uniform(0.2, 12, len(ev))
        # distinct flags per event (a packet holds <= 63 here): flags moved between events, or
        # one event's flags given to another, differ from what was sent
        ev["flags"] = rng.permutation(256)[:len(ev)]
        good = writer.event_packets(k, 0, ev)[0]
        pkt, op = bytearray(good), int(rng.integers(len(OPS)))
        if op == 1:
            pkt[rng.integers(len(pkt))] ^= 1 << int(rng.integers(8))
        elif op == 2:
            pkt = pkt[:rng.integers(len(pkt))]
        elif op == 3:
            pkt = bytearray(rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8))
        elif op == 4:
            pkt += bytes(rng.integers(0, 256, int(rng.integers(1, 32)), dtype=np.uint8))
        elif op >= 5:
            pkt = bytearray(resealed(good, op, rng))
        # the truth: what the sender sent, or for a resealed packet the wire format's reading
        want = (wire_events(bytes(pkt[ccsds.PRIMARY_HEADER_LEN:-ccsds.PEC_LEN])) if op >= 5
                else [(int(e["clock_ns"]), int(np.float32(e["energy_kev"]).view(np.uint32)),
                       int(e["flags"])) for e in ev])
        try:
            got = -1
            if len(pkt) >= 6 and filt.check(*hdr.unpack_from(pkt, 0)):
                plen = 6 + hdr.unpack_from(pkt, 0)[2] + 1
                if len(pkt) >= plen and ccsds.crc16(bytes(pkt[:plen - 2])) == \
                        pec.unpack_from(pkt, plen - 2)[0]:
                    got = decoder(bytes(pkt[:plen]), buf)
        except Exception as exc:  # noqa: BLE001 -- the driver must not raise on a packet
            tally.add("traceback", OPS[op], f"{type(exc).__name__}: {exc}")
            continue
        if got < 0:
            # intact and bytes-appended packets hold the sent packet whole (its length field
            # ends it): refusing one, or a valid resealed one, is a wrong refusal
            if op in (0, 4) or (op >= 5 and want is not None):
                tally.add("wrong_refusal", OPS[op], f"a valid packet of {len(want)} events "
                          "refused")
            else:
                tally.add("clear_error")
        elif want is not None and same_events(buf[:got], want):
            tally.add("ran_ok")
        else:
            tally.add("silently_wrong", OPS[op], f"decoded {got} events, the truth has "
                      f"{None if want is None else len(want)}, or contents differ")
    return tally
