"""The packets crossing the HIL boundary: photon events, cycle marks, commands, nav telemetry.

All multi-octet fields are big-endian (network order), the CCSDS convention.

Instrument -> FSW (telemetry, one link):
- `APID_EVENTS`: secondary header `EVENT_SEC_HDR` (cycle, dwell id, first event clock, number of
  events N), then N events of `EVENT_WIRE_DTYPE` (the flight `EVENT_DTYPE` fields, packed
  big-endian, 13 octets each).
- `APID_CYCLE_END`: `CYCLE_END` (cycle, event packets and events sent in it, target): tells the
  FSW host that cycle k's events are complete, and lets the driver count lost packets per cycle.
- `APID_HEARTBEAT`: `HEARTBEAT` (cycles served, events and packets sent so far), sent by the
  instrument every `HEARTBEAT_S` even while idle: the FSW host's watchdog takes a silence of the
  link (no packet, no heartbeat) longer than its watchdog time for a lost instrument.

FSW -> instrument (telecommand, the other link):
- `APID_CYCLE_REQUEST`: `CYCLE_REQUEST` (cycle, target pulsar index or -1, window start/end as
  MissionTime parts, a stop flag): what the navigator points at in cycle k.

FSW -> ground (telemetry):
- `APID_NAV_SOLUTION`: the cycle number then one `NAV_SOLUTION_DTYPE` record, big-endian.
- `APID_LINK_STATUS`: the cycle number then the driver's and host's counters, `LINK_STATUS_NAMES`
  order, unsigned 64-bit each.
"""

from __future__ import annotations

import struct

import numpy as np

from flightnav.interfaces import EVENT_DTYPE, NAV_SOLUTION_DTYPE
from hil_stub import ccsds

APID_EVENTS = 0x0E1
APID_CYCLE_END = 0x0E2
APID_HEARTBEAT = 0x0E3
APID_CYCLE_REQUEST = 0x0C1
APID_NAV_SOLUTION = 0x0F1
APID_LINK_STATUS = 0x0F2

# The link counters, defined here once: the driver, the host, the link-status packet and the
# command line all take their names from these tuples.
LINK_LAYER_COUNTERS = (     # driver.PacketReceiver
    "bytes_read", "packets_ok", "sync_losses", "bad_header", "bad_crc", "incomplete", "truncated",
    "bytes_discarded", "seq_gaps", "packets_lost", "duplicates", "out_of_sequence", "read_errors",
    "eof")
INSTRUMENT_COUNTERS = (     # driver.InstrumentDriver: the instrument protocol
    "events_received", "events_overflow", "events_lost", "stale_packets", "bad_event_packets",
    "cycle_ends", "cycle_ends_missing", "heartbeats", "instrument_events_sent", "events_stale",
    "events_lost_link")
HOST_COUNTERS = (           # fsw_host: waits for the cycle-end mark
    "link_stalls", "cycle_timeouts", "max_wait_us", "uplinks_refused",
    "checkpoint_write_errors")
LINK_STATUS_NAMES = LINK_LAYER_COUNTERS + INSTRUMENT_COUNTERS + HOST_COUNTERS
LINK_STATUS = struct.Struct(">I" + "Q" * len(LINK_STATUS_NAMES))

EVENT_WIRE_DTYPE = np.dtype([("clock_ns", ">i8"), ("energy_kev", ">f4"), ("flags", "u1")])
EVENT_SEC_HDR = struct.Struct(">IIqH")          # cycle, dwell_id, first_clock_ns, n_events
CYCLE_END = struct.Struct(">IIIh")              # cycle, n_event_packets, n_events, target
CYCLE_REQUEST = struct.Struct(">IhqdqdB")       # cycle, target, t0 sec/frac, t1 sec/frac, stop
HEARTBEAT = struct.Struct(">IQQ")               # cycles served, events sent, packets sent
HEARTBEAT_S = 0.5
# target index of a sync request and of its reply (a cycle-end mark): a restarted FSW host asks
# the instrument to mark the end of everything it sent before (`InstrumentDriver.awaiting_sync`)
SYNC_TARGET = -2
NAV_SOLUTION_WIRE_DTYPE = NAV_SOLUTION_DTYPE.newbyteorder(">")
NAV_SOLUTION_SEC_HDR = struct.Struct(">I")

DEFAULT_EVENTS_PER_PACKET = 256
MAX_EVENTS_PER_PACKET = 4096


def event_packet_len(n_events: int) -> int:
    return (ccsds.PRIMARY_HEADER_LEN + EVENT_SEC_HDR.size + n_events * EVENT_WIRE_DTYPE.itemsize
            + ccsds.PEC_LEN)


CYCLE_END_LEN = ccsds.PRIMARY_HEADER_LEN + CYCLE_END.size + ccsds.PEC_LEN
HEARTBEAT_LEN = ccsds.PRIMARY_HEADER_LEN + HEARTBEAT.size + ccsds.PEC_LEN
CYCLE_REQUEST_LEN = ccsds.PRIMARY_HEADER_LEN + CYCLE_REQUEST.size + ccsds.PEC_LEN
LINK_STATUS_LEN = ccsds.PRIMARY_HEADER_LEN + LINK_STATUS.size + ccsds.PEC_LEN
NAV_SOLUTION_LEN = (ccsds.PRIMARY_HEADER_LEN + NAV_SOLUTION_SEC_HDR.size
                    + NAV_SOLUTION_WIRE_DTYPE.itemsize + ccsds.PEC_LEN)


def instrument_link_filter(max_events_per_packet: int = DEFAULT_EVENTS_PER_PACKET
                           ) -> ccsds.HeaderFilter:
    """What the driver accepts on the instrument -> FSW link (tight lengths: fewer false locks)."""
    return ccsds.HeaderFilter(
        {APID_EVENTS: (event_packet_len(1), event_packet_len(max_events_per_packet)),
         APID_CYCLE_END: (CYCLE_END_LEN, CYCLE_END_LEN),
         APID_HEARTBEAT: (HEARTBEAT_LEN, HEARTBEAT_LEN)}, ccsds.TYPE_TM)


def command_link_filter() -> ccsds.HeaderFilter:
    return ccsds.HeaderFilter({APID_CYCLE_REQUEST: (CYCLE_REQUEST_LEN, CYCLE_REQUEST_LEN)},
                              ccsds.TYPE_TC)


def telemetry_link_filter() -> ccsds.HeaderFilter:
    return ccsds.HeaderFilter({APID_NAV_SOLUTION: (NAV_SOLUTION_LEN, NAV_SOLUTION_LEN),
                               APID_LINK_STATUS: (LINK_STATUS_LEN, LINK_STATUS_LEN)},
                              ccsds.TYPE_TM)


class PacketWriter:
    """Builds packets with a 14-bit sequence count per APID (sender side)."""

    def __init__(self, packet_type: int = ccsds.TYPE_TM):
        self.packet_type = packet_type
        self._seq: dict[int, int] = {}

    def packet(self, apid: int, payload: bytes) -> bytes:
        n = self._seq.get(apid, 0)
        self._seq[apid] = (n + 1) % ccsds.SEQ_COUNT_MOD
        return ccsds.build_packet(apid, n, payload, packet_type=self.packet_type)

    def event_packets(self, cycle: int, dwell_id: int, events: np.ndarray,
                      per_packet: int = DEFAULT_EVENTS_PER_PACKET) -> list[bytes]:
        """`events` (EVENT_DTYPE) split into event packets of at most `per_packet` events."""
        if not 1 <= per_packet <= MAX_EVENTS_PER_PACKET:
            raise ccsds.PacketFormatError(f"event_packets: {per_packet} events per packet outside "
                                          f"1..{MAX_EVENTS_PER_PACKET}")
        if events.dtype != EVENT_DTYPE:
            raise ccsds.PacketFormatError(f"event_packets: events must have dtype {EVENT_DTYPE}, "
                                          f"got {events.dtype}")
        out = []
        for lo in range(0, len(events), per_packet):
            chunk = events[lo:lo + per_packet]
            sec = EVENT_SEC_HDR.pack(cycle, dwell_id, int(chunk["clock_ns"][0]), len(chunk))
            out.append(self.packet(APID_EVENTS, sec + chunk.astype(EVENT_WIRE_DTYPE).tobytes()))
        return out

    def cycle_end(self, cycle: int, n_packets: int, n_events: int, target: int) -> bytes:
        return self.packet(APID_CYCLE_END, CYCLE_END.pack(cycle, n_packets, n_events, target))

    def heartbeat(self, cycles: int, events: int, packets: int) -> bytes:
        return self.packet(APID_HEARTBEAT, HEARTBEAT.pack(cycles & 0xFFFFFFFF, events, packets))

    def cycle_request(self, cycle: int, target: int, t_start, t_end, stop: bool = False) -> bytes:
        return self.packet(APID_CYCLE_REQUEST, CYCLE_REQUEST.pack(
            cycle, target, int(t_start.sec), float(t_start.frac), int(t_end.sec),
            float(t_end.frac), int(stop)))

    def sync_request(self, token: int, t) -> bytes:
        """A request the instrument answers with one cycle-end mark (cycle `token`, target
        SYNC_TARGET) after everything it sent before it."""
        return self.packet(APID_CYCLE_REQUEST, CYCLE_REQUEST.pack(
            token, SYNC_TARGET, int(t.sec), float(t.frac), int(t.sec), float(t.frac), 0))

    def nav_solution(self, rec: np.ndarray) -> bytes:
        body = np.asarray(rec, dtype=NAV_SOLUTION_DTYPE).astype(NAV_SOLUTION_WIRE_DTYPE).tobytes()
        return self.packet(APID_NAV_SOLUTION,
                           NAV_SOLUTION_SEC_HDR.pack(int(rec["cycle"]) & 0xFFFFFFFF) + body)

    def link_status(self, cycle: int, counts: dict) -> bytes:
        vals = [max(0, int(counts.get(name, 0))) for name in LINK_STATUS_NAMES]
        return self.packet(APID_LINK_STATUS, LINK_STATUS.pack(cycle & 0xFFFFFFFF, *vals))


def decode_link_status(packet) -> tuple[int, dict]:
    vals = LINK_STATUS.unpack_from(packet, ccsds.PRIMARY_HEADER_LEN)
    return vals[0], dict(zip(LINK_STATUS_NAMES, vals[1:]))


def decode_events(packet, out: np.ndarray) -> int:
    """Events of one (already checked) event packet into `out` (EVENT_DTYPE); returns N.

    Returns -1 when the secondary header's N disagrees with the packet length or exceeds `out`.
    """
    n = EVENT_SEC_HDR.unpack_from(packet, ccsds.PRIMARY_HEADER_LEN)[3]
    start = ccsds.PRIMARY_HEADER_LEN + EVENT_SEC_HDR.size
    if len(packet) != event_packet_len(n) or n > len(out):
        return -1
    wire = np.frombuffer(packet, dtype=EVENT_WIRE_DTYPE, count=n, offset=start)
    out[:n] = wire
    return n


def decode_nav_solution(packet) -> np.ndarray:
    """The 0-d NAV_SOLUTION_DTYPE record of one nav-solution packet (native byte order)."""
    start = ccsds.PRIMARY_HEADER_LEN + NAV_SOLUTION_SEC_HDR.size
    wire = np.frombuffer(packet, dtype=NAV_SOLUTION_WIRE_DTYPE, count=1, offset=start)
    return wire.astype(NAV_SOLUTION_DTYPE).reshape(())


def decode_cycle_request(packet) -> tuple:
    """(cycle, target, (t0 sec, frac), (t1 sec, frac), stop) of a cycle-request packet."""
    c, tgt, s0, f0, s1, f1, stop = CYCLE_REQUEST.unpack_from(packet, ccsds.PRIMARY_HEADER_LEN)
    return c, tgt, (s0, f0), (s1, f1), bool(stop)
