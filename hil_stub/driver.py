"""Instrument driver: CCSDS packets from a byte stream into the navigator's event-source port.

`PacketReceiver` is the link layer. It reads whatever bytes are available (never blocking) from
a socket, a pipe file descriptor or any object with `readinto`, into a byte ring preallocated at
construction; takes complete packets off the ring into a preallocated packet buffer; checks each
header against a `HeaderFilter` and each packet's CRC; and keeps per-APID sequence counts. When a
header or CRC is bad it has lost sync: it drops octets until the next offset where an acceptable
header starts whose packet also passes its CRC (a raw packet stream has no sync marker; see
`ccsds.HeaderFilter`). Nothing in it raises on the data: every fault is a status counter.

Fault counters (`counters()`): one *sync loss* per corrupted stretch, classified by what broke
the lock (`bad_header`, `bad_crc`, or `incomplete`: the link went idle with a packet still
short of its length while a complete good packet already starts inside it), `truncated` when
the next good packet began inside the extent the broken packet's header claimed (a bit flip
that enlarges the length field looks the same), `bytes_discarded` while searching, and per APID `seq_gaps`/`packets_lost` (sequence count
jumped forward), `duplicates` (the same count again: the copy is dropped) and `out_of_sequence`
(count went backwards).

`InstrumentDriver` adds the instrument protocol of `event_packets`: event packets go into a
preallocated event ring, handed out by `read_events(out) -> n` (the flight `EventSource` port:
never blocks, never allocates buffers), cycle-end packets tell the host that a cycle is
complete and how many events were sent, so lost events are counted. Per packet the hot path
creates only short-lived Python objects (views, ints); no buffer grows.
"""

from __future__ import annotations

import os
import select
import socket
import struct

import numpy as np

from flightnav.event_queue import EventRing
from flightnav.interfaces import EVENT_DTYPE
from hil_stub import ccsds
from hil_stub import event_packets as ep

_HDR = struct.Struct(">HHH")
_PEC = struct.Struct(">H")

COUNTER_NAMES = ep.LINK_LAYER_COUNTERS


class _Reader:
    """Non-blocking `read_into(memoryview) -> n` over a socket, a pipe fd or a file-like object.

    Returns the octets read, 0 when nothing is available now, -1 at end of stream.
    """

    def __init__(self, stream):
        self.stream = stream
        if isinstance(stream, socket.socket):
            stream.setblocking(False)
            self._fn = self._sock
        elif isinstance(stream, int):
            os.set_blocking(stream, False)
            self._fn = self._fd
        elif hasattr(stream, "readinto"):
            self._fn = self._file
        else:
            raise TypeError(f"driver: cannot read from {type(stream).__name__}: need a socket, "
                            "a file descriptor or an object with readinto()")

    def fileno(self):
        if isinstance(self.stream, int):
            return self.stream
        return self.stream.fileno()

    def _sock(self, mv):
        try:
            n = self.stream.recv_into(mv)
        except (BlockingIOError, InterruptedError):
            return 0
        return n if n > 0 else -1

    def _fd(self, mv):
        try:
            n = os.readv(self.stream, [mv])
        except (BlockingIOError, InterruptedError):
            return 0
        return n if n > 0 else -1

    def _file(self, mv):
        try:
            n = self.stream.readinto(mv)
        except (BlockingIOError, InterruptedError):
            return 0
        if n is None:
            return 0
        return n if n > 0 else -1

    def read_into(self, mv) -> int:
        return self._fn(mv)


class LinkWriter:
    """Blocking `write_all(bytes)` to a socket or fd, also when the reader side of the same
    socket made it non-blocking (it then waits in select until the link accepts more)."""

    def __init__(self, stream):
        self.stream = stream
        self._send = stream.send if isinstance(stream, socket.socket) else (
            lambda b: os.write(stream, b))

    def fileno(self):
        return self.stream if isinstance(self.stream, int) else self.stream.fileno()

    def write_all(self, data) -> None:
        view = memoryview(data)
        while view:
            try:
                n = self._send(view)
            except (BlockingIOError, InterruptedError):
                select.select([], [self.fileno()], [], 1.0)
                continue
            view = view[n:]


class PacketReceiver:
    """Byte stream -> checked CCSDS packets, with resynchronisation and fault counters.

    Parameters
    ----------
    stream : socket.socket, int (file descriptor) or object with readinto
    header_filter : ccsds.HeaderFilter
        Acceptable APIDs, type and lengths on this link.
    ring_bytes : int
        Byte ring capacity; at least 4 maximum-length packets.
    max_reads_per_poll : int
        Bound on read calls per `poll()` (bounded work per call).
    """

    def __init__(self, stream, header_filter: ccsds.HeaderFilter, ring_bytes: int = 1 << 20,
                 max_reads_per_poll: int = 64):
        self._reader = _Reader(stream)
        self.filter = header_filter
        self.max_packet_len = header_filter.max_packet_len
        cap = max(int(ring_bytes), 4 * self.max_packet_len)
        self._ring = np.zeros(cap, dtype=np.uint8)
        self._ring_mv = memoryview(self._ring)
        self._cap = cap
        self._head = 0          # ring index of the oldest unparsed octet
        self._fill = 0          # unparsed octets held
        self._abs = 0           # stream offset of _head (octets consumed so far)
        self._pkt = np.zeros(self.max_packet_len, dtype=np.uint8)
        self._pkt_mv = memoryview(self._pkt)
        # resync scans a bounded window (a few packets) per failed candidate
        self._scan_len = min(cap, max(4096, 2 * self.max_packet_len))
        self._scan = np.zeros(self._scan_len, dtype=np.uint8)
        self.max_reads_per_poll = int(max_reads_per_poll)
        self.locked = True
        self._waiting = 0       # length of the packet at the head still incomplete (0: none)
        self._suspect_end = -1  # stream offset where the packet that broke the lock claimed to end
        self._last_seq = {apid: -1 for apid in header_filter.lengths}
        self.counts = dict.fromkeys(COUNTER_NAMES, 0)

    # ---- input --------------------------------------------------------------------------

    def fileno(self) -> int:
        return self._reader.fileno()

    def poll(self) -> int:
        """Read what is available (without blocking) and handle every complete packet.

        Returns the number of good packets handled.
        """
        n_good = self._parse()
        for _ in range(self.max_reads_per_poll):
            free = self._cap - self._fill
            if free == 0:
                break
            w = (self._head + self._fill) % self._cap
            k = min(free, self._cap - w)
            try:
                n = self._reader.read_into(self._ring_mv[w:w + k])
            except OSError:
                self.counts["read_errors"] += 1
                break
            if n <= 0:
                if n < 0:
                    self.counts["eof"] = 1
                break
            self._fill += n
            self.counts["bytes_read"] += n
            n_good += self._parse()
            if n < k:
                break
        # the link is idle now: a packet still waiting for octets may never complete (truncated,
        # or a length field hit) while good packets sit behind it; look for one
        while self._waiting > self._fill and self._lookahead():
            n_good += self._parse()
        return n_good

    def _lookahead(self) -> bool:
        """If a complete good packet starts inside the pending octets, drop what precedes it."""
        n = min(self._fill, self._scan_len)
        h = self._head
        first = min(n, self._cap - h)
        self._scan[:first] = self._ring[h:h + first]
        if first < n:
            self._scan[first:n] = self._ring[:n - first]
        scan_mv = memoryview(self._scan)
        checked = 0
        for c in self.filter.candidates(self._scan[:n]):
            c = int(c)
            if c == 0:
                continue
            w0, w1, w2 = _HDR.unpack_from(scan_mv, c)
            plen = ccsds.PRIMARY_HEADER_LEN + w2 + 1
            if not self.filter.check(w0, w1, w2) or c + plen > n:
                continue
            checked += 1
            if ccsds.crc16(scan_mv[c:c + plen - 2]) == _PEC.unpack_from(scan_mv, c + plen - 2)[0]:
                if self.locked:
                    self.locked = False
                    self.counts["sync_losses"] += 1
                    self.counts["incomplete"] += 1
                    self._suspect_end = self._abs + self._waiting
                self.counts["bytes_discarded"] += c
                self._consume(c)
                self._waiting = 0
                return True
            if checked >= 64:
                break
        return False

    def flush_end_of_stream(self) -> None:
        """At the end of the stream: a packet left incomplete in the ring counts as truncated."""
        self._parse()
        if self._fill > 0:
            if self.locked:
                self.counts["sync_losses"] += 1
            self.counts["truncated"] += 1
            self.counts["bytes_discarded"] += self._fill
            self._consume(self._fill)

    # ---- parsing ------------------------------------------------------------------------

    def _copy_out(self, n: int) -> None:
        """The first n unparsed octets into the packet buffer (two slices across the wrap)."""
        h = self._head
        first = min(n, self._cap - h)
        self._pkt[:first] = self._ring[h:h + first]
        if first < n:
            self._pkt[first:n] = self._ring[:n - first]

    def _consume(self, n: int) -> None:
        self._head = (self._head + n) % self._cap
        self._fill -= n
        self._abs += n

    def _lose_sync(self, reason: str, claimed_len: int) -> None:
        self.counts["bytes_discarded"] += 1
        if self.locked:
            self.locked = False
            self.counts["sync_losses"] += 1
            self.counts[reason] += 1
            self._suspect_end = self._abs + claimed_len if claimed_len else -1
        self._consume(1)
        self._skip_to_candidate()

    def _skip_to_candidate(self) -> None:
        """Drop octets up to the next offset where an acceptable header could start."""
        n = min(self._fill, self._scan_len)
        if n < ccsds.PRIMARY_HEADER_LEN:
            return
        h = self._head
        first = min(n, self._cap - h)
        self._scan[:first] = self._ring[h:h + first]
        if first < n:
            self._scan[first:n] = self._ring[:n - first]
        cand = self.filter.candidates(self._scan[:n])
        skip = int(cand[0]) if len(cand) else n - (ccsds.PRIMARY_HEADER_LEN - 1)
        if skip > 0:
            self.counts["bytes_discarded"] += skip
            self._consume(skip)

    def _parse(self) -> int:
        n_good = 0
        hdr_len = ccsds.PRIMARY_HEADER_LEN
        # bounded: every pass consumes at least one octet or returns
        for _ in range(self._cap + 1):
            if self._fill < hdr_len:
                return n_good
            self._copy_out(hdr_len)
            w0, w1, w2 = _HDR.unpack_from(self._pkt_mv, 0)
            if not self.filter.check(w0, w1, w2):
                self._lose_sync("bad_header", 0)
                continue
            plen = hdr_len + w2 + 1
            if self._fill < plen:
                self._waiting = plen
                return n_good
            self._waiting = 0
            self._copy_out(plen)
            pkt = self._pkt_mv[:plen]
            if ccsds.crc16(pkt[:plen - 2]) != _PEC.unpack_from(pkt, plen - 2)[0]:
                self._lose_sync("bad_crc", plen)
                continue
            if not self.locked:
                self.locked = True
                if 0 <= self._suspect_end and self._abs < self._suspect_end:
                    self.counts["truncated"] += 1
                self._suspect_end = -1
            start = self._abs
            self._consume(plen)
            apid = w0 & ccsds.APID_MAX
            if self._sequence_ok(apid, w1 & (ccsds.SEQ_COUNT_MOD - 1)):
                self.counts["packets_ok"] += 1
                n_good += 1
                self.handle(apid, pkt, start)
        return n_good

    def _sequence_ok(self, apid: int, seq: int) -> bool:
        last = self._last_seq[apid]
        self._last_seq[apid] = seq
        if last < 0:
            return True
        d = (seq - last - 1) % ccsds.SEQ_COUNT_MOD
        if d == 0:
            return True
        if d == ccsds.SEQ_COUNT_MOD - 1:
            self.counts["duplicates"] += 1
            return False
        if d < ccsds.SEQ_COUNT_MOD // 2:
            self.counts["seq_gaps"] += 1
            self.counts["packets_lost"] += d
            return True
        self.counts["out_of_sequence"] += 1
        self._last_seq[apid] = last
        return False

    def handle(self, apid: int, packet: memoryview, offset: int) -> None:
        """Called for every good packet (a view valid only during the call)."""

    def counters(self) -> dict:
        return dict(self.counts)


class InstrumentDriver(PacketReceiver):
    """The FSW's instrument driver: event packets -> event ring -> `read_events(out)`.

    Parameters
    ----------
    stream : socket.socket, int or file-like
        The instrument -> FSW link.
    event_capacity : int
        Event ring size (a whole cycle of events must fit: the host steps the navigator once
        the cycle is complete).
    ring_bytes : int
        Byte ring size.
    poll_on_read : bool
        `read_events` first polls the stream (default); the host may poll itself instead.
    max_events_per_packet : int
        Largest event packet the instrument sends (longer ones are taken for bad headers).
    """

    def __init__(self, stream, event_capacity: int = 1 << 18, ring_bytes: int = 1 << 20,
                 poll_on_read: bool = True,
                 max_events_per_packet: int = ep.DEFAULT_EVENTS_PER_PACKET):
        super().__init__(stream, ep.instrument_link_filter(max_events_per_packet),
                         ring_bytes=ring_bytes)
        self._events = EventRing(int(event_capacity))
        self._ev_scratch = np.zeros(int(max_events_per_packet), dtype=EVENT_DTYPE)
        self.poll_on_read = poll_on_read
        self.current_cycle = 0
        self.last_cycle_end = -1
        self.last_cycle_end_target = -1
        self._cycle_events = 0
        self._cycle_packets = 0
        self.counts.update(dict.fromkeys(ep.INSTRUMENT_COUNTERS, 0))
        # a restarted host: everything before the instrument's sync mark (cycle `sync_token`,
        # target SYNC_TARGET) was sent to the host that died; its events count as stale
        self.awaiting_sync = False
        self.sync_token = -1

    @property
    def pending(self) -> int:
        return self._events.pending

    def begin_cycle(self, cycle: int) -> None:
        """The host starts cycle `cycle`: event packets of earlier cycles are stale from now on."""
        if cycle > self.current_cycle and self.last_cycle_end < self.current_cycle:
            self.counts["cycle_ends_missing"] += 1
        self.current_cycle = int(cycle)
        self._cycle_events = 0
        self._cycle_packets = 0

    def cycle_complete(self, cycle: int) -> bool:
        return self.last_cycle_end >= cycle

    def _stale(self, packet) -> None:
        self.counts["stale_packets"] += 1
        n_stale = ep.EVENT_SEC_HDR.unpack_from(packet, ccsds.PRIMARY_HEADER_LEN)[3]
        if len(packet) == ep.event_packet_len(n_stale):   # CRC-good and consistent
            self.counts["events_stale"] += n_stale

    def _handle_before_sync(self, apid: int, packet) -> bool:
        """While awaiting the sync mark: True when the packet is used up here."""
        if apid == ep.APID_EVENTS:
            self._stale(packet)
            return True
        if apid == ep.APID_CYCLE_END:
            cycle, _n_packets, _n_events, target = ep.CYCLE_END.unpack_from(
                packet, ccsds.PRIMARY_HEADER_LEN)
            self.counts["cycle_ends"] += 1
            if target == ep.SYNC_TARGET and cycle == self.sync_token:
                self.awaiting_sync = False
            return True
        return False                         # heartbeats count as ever

    def handle(self, apid: int, packet: memoryview, offset: int) -> None:
        if self.awaiting_sync and self._handle_before_sync(apid, packet):
            return
        if apid == ep.APID_EVENTS:
            cycle = ep.EVENT_SEC_HDR.unpack_from(packet, ccsds.PRIMARY_HEADER_LEN)[0]
            if cycle < self.current_cycle:
                self._stale(packet)
                return
            n = ep.decode_events(packet, self._ev_scratch)
            if n < 0 or (n > 0 and self._ev_scratch["clock_ns"][0] != ep.EVENT_SEC_HDR.unpack_from(
                    packet, ccsds.PRIMARY_HEADER_LEN)[2]):
                self.counts["bad_event_packets"] += 1     # CRC-good but inconsistent: refuse
                return
            self._cycle_events += n
            self._cycle_packets += 1
            self.counts["events_received"] += n
            self.counts["events_overflow"] += self._events.push(self._ev_scratch[:n])
        elif apid == ep.APID_HEARTBEAT:
            _cycles, events_sent, _packets = ep.HEARTBEAT.unpack_from(packet,
                                                                       ccsds.PRIMARY_HEADER_LEN)
            self.counts["heartbeats"] += 1
            self.counts["instrument_events_sent"] = int(events_sent)
            self.settle_losses()
        elif apid == ep.APID_CYCLE_END:
            cycle, n_packets, n_events, target = ep.CYCLE_END.unpack_from(
                packet, ccsds.PRIMARY_HEADER_LEN)
            self.counts["cycle_ends"] += 1
            if target == ep.SYNC_TARGET:        # a late copy of a sync mark: not a cycle's end
                return
            if cycle > self.last_cycle_end:     # the first copy of this cycle's mark
                if cycle == self.current_cycle and n_events > self._cycle_events:
                    self.counts["events_lost"] += n_events - self._cycle_events
                self.last_cycle_end = cycle
                self.last_cycle_end_target = target

    def settle_losses(self) -> None:
        """Events lost on the link, from the instrument's own count (its last heartbeat):
        sent = received + stale + lost on the link (dropped, truncated or corrupted packets);
        of those received, `events_overflow` did not fit the ring."""
        self.counts["events_lost_link"] = max(0, self.counts["instrument_events_sent"]
                                              - self.counts["events_received"]
                                              - self.counts["events_stale"])

    def read_events(self, out: np.ndarray) -> int:
        """Flight `EventSource` port: up to len(out) queued events into `out`; returns how many."""
        if self.poll_on_read:
            self.poll()
        return self._events.read_events(out)

    def clear_events(self) -> int:
        return self._events.clear()


class CollectingReceiver(PacketReceiver):
    """A receiver that keeps a copy of every good packet (ground / instrument side, tests)."""

    def __init__(self, stream, header_filter, ring_bytes: int = 1 << 20):
        super().__init__(stream, header_filter, ring_bytes=ring_bytes)
        self.packets: list[tuple[int, bytes]] = []

    def handle(self, apid, packet, offset):
        self.packets.append((apid, bytes(packet)))
