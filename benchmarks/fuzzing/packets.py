"""Event packets (`hil_stub.event_packets`), in process: each input one CCSDS event packet,
intact or mutated (a bit flipped, truncated, random bytes, bytes appended), through the
driver's packet checks (header filter, CRC-16, then the event decoder) as
`hil_stub.driver.PacketReceiver._parse` applies them.

Oracle: the packet's sender knows what it sent; an accepted packet must decode to exactly those
events (bit for bit), else silently_wrong. A refusal is a status (no exception).
"""

from __future__ import annotations

import struct

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from flightnav.interfaces import EVENT_DTYPE
from hil_stub import ccsds
from hil_stub.event_packets import PacketWriter, decode_events, instrument_link_filter

OPS = ("intact", "bit flip", "truncated", "random bytes", "bytes appended")


def fuzz_packets(n: int, rng, decoder=decode_events) -> Tally:
    hdr, pec = struct.Struct(">HHH"), struct.Struct(">H")
    filt, writer = instrument_link_filter(), PacketWriter()
    tally, buf = Tally(), np.zeros(4096, dtype=EVENT_DTYPE)
    for k in range(n):
        ev = np.zeros(int(rng.integers(1, 64)), dtype=EVENT_DTYPE)
        ev["clock_ns"] = np.sort(rng.integers(0, 2**62, len(ev)))
        ev["energy_kev"] = rng.uniform(0.2, 12, len(ev))
        good = writer.event_packets(k, 0, ev)[0]
        pkt, op = bytearray(good), int(rng.integers(5))
        if op == 1:
            pkt[rng.integers(len(pkt))] ^= 1 << int(rng.integers(8))
        elif op == 2:
            pkt = pkt[:rng.integers(len(pkt))]
        elif op == 3:
            pkt = bytearray(rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8))
        elif op == 4:
            pkt += bytes(rng.integers(0, 256, int(rng.integers(1, 32)), dtype=np.uint8))
        try:
            if len(pkt) < 6 or not filt.check(*hdr.unpack_from(pkt, 0)):
                tally.add("clear_error")
                continue
            plen = 6 + hdr.unpack_from(pkt, 0)[2] + 1
            if len(pkt) < plen or ccsds.crc16(bytes(pkt[:plen - 2])) != \
                    pec.unpack_from(pkt, plen - 2)[0]:
                tally.add("clear_error")
                continue
            got = decoder(bytes(pkt[:plen]), buf)
        except Exception as exc:  # noqa: BLE001 -- the driver must not raise on a packet
            tally.add("traceback", OPS[op], f"{type(exc).__name__}: {exc}")
            continue
        if got < 0:
            tally.add("clear_error")
        elif got == len(ev) and np.array_equal(buf[:got], ev):
            tally.add("ran_ok")
        else:
            tally.add("silently_wrong", OPS[op], f"decoded {got} events, sent {len(ev)}, "
                      "contents differ")
    return tally
