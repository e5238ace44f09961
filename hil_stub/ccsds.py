"""CCSDS Space Packet framing (CCSDS 133.0-B-2) with a CRC-16 packet error control field.

A packet is the 6-octet primary header, the packet data field, and here always a 2-octet packet
error control (PEC) word at the end of the data field:

    octets 0-1  version (3 bits, 000) | type (1: 0 telemetry, 1 telecommand)
                | secondary-header flag (1) | APID (11)
    octets 2-3  sequence flags (2 bits; 11 = unsegmented) | sequence count (14, per APID, mod 2^14)
    octets 4-5  packet data length = (octets in the packet data field) - 1
    octets 6..  secondary header (if flagged) + user data + PEC (CRC-16/CCITT, big-endian)

The PEC is CRC-16/CCITT-FALSE (polynomial x^16 + x^12 + x^5 + 1, initial value 0xFFFF, no
reflection, no final XOR: the CCSDS frame error control code) over every octet of the packet
before it, primary header included. `binascii.crc_hqx` computes exactly that polynomial with a
given initial value in C; `crc16_reference` is the bitwise definition the tests compare it with.

Why not the `spacepackets` package: the flight side of this boundary (the driver) must carry
its own framing code, small enough to review line by line, with fixed buffers, no allocation
per packet and status values instead of exceptions; `spacepackets` builds Python objects per
packet and raises on malformed input. The format itself is the standard one, so packets written
here parse with any CCSDS tool.
"""

from __future__ import annotations

import binascii
import struct

import numpy as np

from ephemeris.errors import XnavError

PRIMARY_HEADER_LEN = 6
PEC_LEN = 2
MIN_PACKET_LEN = PRIMARY_HEADER_LEN + PEC_LEN    # data field holds at least the PEC
MAX_PACKET_LEN = PRIMARY_HEADER_LEN + 65536      # data length field is 16 bits

VERSION = 0
TYPE_TM = 0
TYPE_TC = 1
SEQ_CONTINUATION = 0b00
SEQ_FIRST = 0b01
SEQ_LAST = 0b10
SEQ_UNSEGMENTED = 0b11
APID_MAX = 0x7FF
APID_IDLE = 0x7FF                # reserved by the standard for idle packets
SEQ_COUNT_MOD = 1 << 14

_HDR = struct.Struct(">HHH")
_PEC = struct.Struct(">H")


class PacketFormatError(XnavError, ValueError):
    """A packet could not be built: a field is out of its range (ground/sim side only)."""


def crc16(data, init: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of a bytes-like object (CCSDS error control polynomial)."""
    return binascii.crc_hqx(data, init)


def crc16_reference(data: bytes, init: int = 0xFFFF) -> int:
    """Bitwise CRC-16/CCITT-FALSE: the definition, for tests of `crc16`."""
    crc = init
    for byte in bytes(data):
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def pack_primary_header(apid: int, seq_count: int, data_len: int, *, packet_type: int = TYPE_TM,
                        sec_hdr: bool = True, seq_flags: int = SEQ_UNSEGMENTED) -> bytes:
    """The 6-octet primary header; `data_len` is the packet data field length in octets."""
    if not 0 <= apid <= APID_MAX:
        raise PacketFormatError(f"pack_primary_header: APID {apid} outside 0..{APID_MAX}")
    if packet_type not in (TYPE_TM, TYPE_TC):
        raise PacketFormatError(f"pack_primary_header: packet type {packet_type} is not 0 or 1")
    if not 0 <= seq_flags <= 3:
        raise PacketFormatError(f"pack_primary_header: sequence flags {seq_flags} outside 0..3")
    if not 1 <= data_len <= 65536:
        raise PacketFormatError(f"pack_primary_header: data field of {data_len} octets outside "
                                "1..65536")
    w0 = (VERSION << 13) | (packet_type << 12) | (int(bool(sec_hdr)) << 11) | apid
    w1 = (seq_flags << 14) | (int(seq_count) % SEQ_COUNT_MOD)
    return _HDR.pack(w0, w1, data_len - 1)


def build_packet(apid: int, seq_count: int, payload: bytes, *, packet_type: int = TYPE_TM,
                 sec_hdr: bool = True, seq_flags: int = SEQ_UNSEGMENTED) -> bytes:
    """One complete packet: header + `payload` (secondary header and user data) + PEC."""
    hdr = pack_primary_header(apid, seq_count, len(payload) + PEC_LEN, packet_type=packet_type,
                              sec_hdr=sec_hdr, seq_flags=seq_flags)
    body = hdr + bytes(payload)
    return body + _PEC.pack(crc16(body))


class PrimaryHeader:
    """Decoded primary header fields (plain ints)."""

    __slots__ = ("version", "packet_type", "sec_hdr", "apid", "seq_flags", "seq_count",
                 "data_len", "packet_len")

    def __init__(self, w0: int, w1: int, w2: int):
        self.version = w0 >> 13
        self.packet_type = (w0 >> 12) & 1
        self.sec_hdr = (w0 >> 11) & 1
        self.apid = w0 & APID_MAX
        self.seq_flags = w1 >> 14
        self.seq_count = w1 & (SEQ_COUNT_MOD - 1)
        self.data_len = w2 + 1
        self.packet_len = PRIMARY_HEADER_LEN + self.data_len

    def __repr__(self) -> str:
        return (f"PrimaryHeader(version={self.version}, type={self.packet_type}, "
                f"sec_hdr={self.sec_hdr}, apid={self.apid:#05x}, seq_flags={self.seq_flags}, "
                f"seq_count={self.seq_count}, data_len={self.data_len})")


def parse_primary_header(buf, offset: int = 0) -> PrimaryHeader:
    """Decode the primary header at `buf[offset:offset+6]` (no validity check)."""
    return PrimaryHeader(*_HDR.unpack_from(buf, offset))


# Parse status values (the driver's parser never raises)
PARSE_OK = 0
PARSE_NEED_MORE = 1      # header or packet not yet complete in the buffer
PARSE_BAD_HEADER = 2     # version, type, APID, sequence flags or length not acceptable
PARSE_BAD_CRC = 3

PARSE_NAMES = {PARSE_OK: "ok", PARSE_NEED_MORE: "need_more", PARSE_BAD_HEADER: "bad_header",
               PARSE_BAD_CRC: "bad_crc"}


class HeaderFilter:
    """What a receiver accepts as a plausible primary header, for parsing and resynchronising.

    A raw byte stream of space packets carries no sync marker, so the receiver re-finds packet
    boundaries by looking for a header that passes this filter (version 0, expected type, a known
    APID, unsegmented, length within the known size for that APID) *and* whose packet passes its
    CRC: a false lock needs a 16-bit CRC collision on top of about 20 fixed header bits.

    Parameters
    ----------
    lengths : dict[int, tuple[int, int]]
        APID -> (min, max) total packet length in octets.
    packet_type : int
        TYPE_TM or TYPE_TC expected on this link.
    sec_hdr : int or None
        Required secondary-header flag (None: either).
    """

    def __init__(self, lengths: dict, packet_type: int = TYPE_TM, sec_hdr: int | None = 1):
        self.packet_type = int(packet_type)
        self.lengths = {int(a): (int(lo), int(hi)) for a, (lo, hi) in lengths.items()}
        self.max_packet_len = max(hi for _, hi in self.lengths.values())
        # word 0 is fully determined by (type, sec_hdr, apid): a 64 Ki lookup of allowed values
        w0_ok = np.zeros(1 << 16, dtype=bool)
        for apid in self.lengths:
            for sec in ((0, 1) if sec_hdr is None else (int(sec_hdr),)):
                w0_ok[(VERSION << 13) | (self.packet_type << 12) | (sec << 11) | apid] = True
        self._w0_ok = w0_ok

    def check(self, w0: int, w1: int, w2: int) -> bool:
        """True when the three header words are acceptable."""
        if not self._w0_ok[w0] or (w1 >> 14) != SEQ_UNSEGMENTED:
            return False
        lo, hi = self.lengths[w0 & APID_MAX]
        n = PRIMARY_HEADER_LEN + w2 + 1
        return lo <= n <= hi

    def candidates(self, view: np.ndarray) -> np.ndarray:
        """Offsets in the uint8 array `view` where an acceptable header could start.

        Vectorised over the whole view (used only when resynchronising); offsets whose header
        runs past the end of `view` are not returned.
        """
        n = len(view) - PRIMARY_HEADER_LEN + 1
        if n <= 0:
            return np.zeros(0, dtype=np.intp)
        v = view.astype(np.uint16)
        w0 = (v[:n] << 8) | v[1:n + 1]
        ok = self._w0_ok[w0] & ((view[2:n + 2] >> 6) == SEQ_UNSEGMENTED)
        return np.flatnonzero(ok)
