"""The navigator's checkpoint: its critical state as a versioned, CRC-protected blob.

Flight software survives a processor reset by restoring what it cannot rebuild from the load
document: the filter state and covariance (direction-error angles included), the cycle counter
and filter epoch, the onboard TDB - tau integral, the timing-model table (current and pending
uploads, as par text through the uplink codec, `flightnav.model_codec`, with windows, suspect marks
and rejection runs), the schedule position, the counters and the navigation-fault monitor.
What is rebuilt instead: everything the load document gives (configuration, catalogue, onboard
ephemeris, the TOA estimators), the work buffers, and the running dwell: its events were in
volatile memory, so a restored navigator retries that pulsar from the next cycle.

Layout (big-endian):

    header  : magic b"XNCK", version u16, n_filter u16, payload length u32,
              CRC32 of the pulsar names u32, CRC32 of the configuration u32      (20 bytes)
    payload : UTF-8 JSON (floats written by repr: exact round trip, inf/NaN allowed)
    trailer : CRC32 of header + payload u32

Nothing here does I/O: the navigator builds the bytes, the host stores them. Decoding never
raises on a bad blob: it returns a `CheckpointStatus`. A valid CRC says the bytes are the ones
written, not that what was written can be flown (a writer's bug, a blob forged or from another
mission phase): `contents_ok` checks the decoded values before any is used.
"""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np

from flightnav.scheduler import MODE_DWELL, MODE_IDLE
from flightnav.status import CheckpointStatus

MAGIC = b"XNCK"
VERSION = 2      # 2: timing-model entries carry the upload covariance and red-noise level
_HEADER = struct.Struct(">4sHHIII")
_CRC = struct.Struct(">I")


def _crc(data: bytes) -> int:
    return zlib.crc32(data) & 0xFFFFFFFF


def pulsar_crc(names) -> int:
    return _crc("\n".join(names).encode("utf-8"))


def config_crc(config) -> int:
    """CRC32 of the configuration's repr (frozen dataclasses: every field, floats exact)."""
    return _crc(repr(config).encode("utf-8"))


def encode(state: dict, n_filter: int, names, config, crcs=None) -> bytes:
    """The blob of a state dictionary (`Navigator.checkpoint` builds the dictionary); `crcs`:
    (pulsar_crc(names), config_crc(config)) when the caller already has them."""
    payload = json.dumps(state, separators=(",", ":")).encode("utf-8")
    p_crc, c_crc = crcs if crcs is not None else (pulsar_crc(names), config_crc(config))
    head = _HEADER.pack(MAGIC, VERSION, int(n_filter), len(payload), p_crc, c_crc)
    body = head + payload
    return body + _CRC.pack(_crc(body))


def decode(blob, n_filter: int, names, config):
    """(status, state dictionary or None) of a blob, checked against the navigator reading it."""
    try:
        blob = bytes(blob)
    except (TypeError, ValueError):
        return CheckpointStatus.TOO_SHORT, None
    if len(blob) < _HEADER.size + _CRC.size:
        return CheckpointStatus.TOO_SHORT, None
    magic, version, n_f, length, p_crc, c_crc = _HEADER.unpack_from(blob, 0)
    if magic != MAGIC:
        return CheckpointStatus.BAD_MAGIC, None
    if _CRC.unpack_from(blob, len(blob) - _CRC.size)[0] != _crc(blob[:-_CRC.size]):
        return CheckpointStatus.BAD_CRC, None
    if version != VERSION:
        return CheckpointStatus.BAD_VERSION, None
    if _HEADER.size + length + _CRC.size != len(blob):
        return CheckpointStatus.BAD_LENGTH, None
    if p_crc != pulsar_crc(names):
        return CheckpointStatus.WRONG_PULSARS, None
    if n_f != int(n_filter) or c_crc != config_crc(config):
        return CheckpointStatus.WRONG_CONFIG, None
    try:
        state = json.loads(blob[_HEADER.size:_HEADER.size + length].decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return CheckpointStatus.BAD_PAYLOAD, None
    if not isinstance(state, dict):
        return CheckpointStatus.BAD_PAYLOAD, None
    return CheckpointStatus.OK, state


# ---- what a decoded state must satisfy before it is used ---------------------------------------

MAX_CYCLE = 2**31 - 1
SYMMETRY_RTOL = 1e-9             # |P - P^T| relative to the largest variance


def _count_ok(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= MAX_CYCLE


def contents_ok(d: dict, n_filter: int, n_pulsars: int, grid_s, not_after=None) -> bool:
    """Whether a decoded state can be flown: cycle k in 0 .. MAX_CYCLE and not after cycle
    `not_after` (now), 0 <= k_state <= k, every counter a non-negative integer, x finite, P
    finite, symmetric (to SYMMETRY_RTOL) and positive definite (Cholesky), TDB - tau and the
    last accepted epoch finite, the latter between the grid's start and the state epoch, and
    the schedule's pulsar indices inside the table. `grid_s(k)`: the epoch of cycle k."""
    if not all(_count_ok(d.get(name)) for name in _NAV_INTS):
        return False
    k, k_state = d["k"], d["k_state"]
    if k_state > k or (not_after is not None and k > int(not_after)):
        return False
    if not all(_count_ok(v) for v in list(d["fault_counts"].values()) + list(d["log_by_code"])):
        return False
    x = np.asarray(d["x"], dtype=np.float64)
    P = np.asarray(d["P"], dtype=np.float64)
    if x.shape != (n_filter,) or P.shape != (n_filter * n_filter,):
        return False
    P = P.reshape(n_filter, n_filter)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        return False
    scale = float(np.max(np.abs(np.diag(P))))
    if not scale > 0.0 or np.max(np.abs(P - P.T)) > SYMMETRY_RTOL * scale:
        return False
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return False
    t_accept, tdb_tau = float(d["t_last_accept_s"]), float(d["tdb_minus_tau_s"])
    if not (np.isfinite(tdb_tau) and grid_s(0) - 1e-6 <= t_accept <= grid_s(k_state) + 1e-6):
        return False
    sch = d["schedule"]
    return (-1 <= int(sch["target"]) < n_pulsars and 0 <= int(sch["rr"]) < max(n_pulsars, 1)
            and int(sch["left"]) >= 0 and len(sch["skip"]) == n_pulsars)


# ---- the parts' state <-> plain JSON values ----------------------------------------------------

def _floats(a) -> list:
    return [float(v) for v in np.asarray(a, dtype=np.float64).reshape(-1)]


def timing_state(tm, to_text) -> dict:
    """The timing-model table (`flightnav.timing_manager.TimingModelManager`)."""
    return {
        "model": [to_text(m) if m is not None else None for m in tm.model],
        "has_model": [bool(v) for v in tm.has_model],
        "fit_s": _floats(tm.fit_s), "valid_from_s": _floats(tm.valid_from_s),
        "valid_until_s": _floats(tm.valid_until_s),
        "suspect": [int(v) for v in tm.suspect],
        "consecutive_rejections": [int(v) for v in tm.consecutive_rejections],
        "last_glitch_s": _floats(tm.last_glitch_s), "n_applied": [int(v) for v in tm.n_applied],
        "has_cov": [bool(v) for v in tm.has_cov], "cov": tm.cov.tolist(),
        "red_noise_q": _floats(tm.red_noise_q), "f0_hz": _floats(tm.f0_hz),
        "p_has_cov": tm._p_has_cov.tolist(), "p_cov": tm._p_cov.tolist(), "p_q": tm._p_q.tolist(),
        "p_used": [[bool(v) for v in row] for row in tm._p_used],
        "p_model": [[to_text(m) if m is not None else None for m in row] for row in tm._p_model],
        "p_fit_s": tm._p_fit_s.tolist(), "p_from_s": tm._p_from_s.tolist(),
        "p_until_s": tm._p_until_s.tolist(), "p_seq": tm._p_seq.tolist(), "seq": int(tm._seq),
    }


def set_timing_state(tm, d: dict, from_text) -> None:
    n = len(tm.names)
    tm.model = [from_text(t) if t is not None else None for t in d["model"]][:n]
    tm.has_model[:] = d["has_model"]
    for name in ("fit_s", "valid_from_s", "valid_until_s", "suspect", "consecutive_rejections",
                 "last_glitch_s", "n_applied", "has_cov", "cov", "red_noise_q", "f0_hz"):
        getattr(tm, name)[:] = d[name]
    tm._p_used[:] = d["p_used"]
    tm._p_model = [[from_text(t) if t is not None else None for t in row] for row in d["p_model"]]
    tm._p_fit_s[:] = d["p_fit_s"]
    tm._p_from_s[:] = d["p_from_s"]
    tm._p_until_s[:] = d["p_until_s"]
    tm._p_seq[:] = d["p_seq"]
    tm._p_has_cov[:] = d["p_has_cov"]
    tm._p_cov[:] = d["p_cov"]
    tm._p_q[:] = d["p_q"]
    tm._seq = int(d["seq"])


_SCHEDULE_INTS = ("mode", "target", "left", "rr", "dwell_start_k", "dwell_cycle",
                  "n_sun_exclusions")


def schedule_state(sch) -> dict:
    d = {name: int(getattr(sch, name)) for name in _SCHEDULE_INTS}
    d["suspended"] = bool(sch.suspended)
    d["skip"] = [bool(v) for v in sch.skip]
    return d


def set_schedule_state(sch, d: dict, mode_dwell: int, mode_idle: int) -> None:
    """The schedule position; a dwell that was running is retried (its events are lost)."""
    for name in _SCHEDULE_INTS:
        setattr(sch, name, int(d[name]))
    sch.suspended = bool(d["suspended"])
    sch.skip[:] = d["skip"]
    sch.sun_flag = False
    if sch.mode == mode_dwell:
        sch.rr = sch.target
        sch.mode, sch.target, sch.left, sch.dwell_cycle = mode_idle, -1, 0, 0


# ---- the navigator's side (called by the thin methods of `Navigator`) ------------------------

_NAV_INTS = ("k", "k_state", "last_dwell_events", "n_accepted", "n_rejected", "n_dwells",
             "n_internal_faults", "n_restores", "n_cold_starts")


def navigator_state(nav, to_text) -> dict:
    """The critical state of a navigator as plain JSON values."""
    d = {name: int(getattr(nav, name)) for name in _NAV_INTS}
    d.update(x=_floats(nav.ekf.x), P=_floats(nav.ekf.P), nis=float(nav.ekf.nis),
             tdb_minus_tau_s=float(nav.tdb_minus_tau.value_s),
             t_last_accept_s=float(nav._t_last_accept_s),
             fault_counts=dict(nav.fault_counts), last_fault=str(nav.last_fault),
             log_total=int(nav.log.total), log_by_code=[int(v) for v in nav.log.by_code],
             n_unexpected_events=int(nav.frame.n_unexpected_events),
             n_bad_events=int(nav.frame.n_bad_events),
             timing=timing_state(nav.timing, to_text), schedule=schedule_state(nav.schedule),
             monitor=nav.nav_monitor.state())
    return d


def set_navigator_state(nav, d: dict, from_text) -> None:
    """Write a decoded state into a freshly built navigator (same load document)."""
    n = nav.n_filter
    x = np.array(d["x"], dtype=np.float64)
    P = np.array(d["P"], dtype=np.float64).reshape(n, n)
    if x.shape != (n,) or nav.ekf.initialise(x, P) != 0:
        raise ValueError("checkpoint: x/P do not form a finite, positive definite estimate")
    nav.ekf.nis = float(d["nis"])
    for name in _NAV_INTS:
        setattr(nav, name, int(d[name]))
    nav.tdb_minus_tau.value_s = float(d["tdb_minus_tau_s"])
    nav._t_last_accept_s = float(d["t_last_accept_s"])
    nav.fault_counts = {str(k): int(v) for k, v in d["fault_counts"].items()}
    nav.last_fault = str(d["last_fault"])
    nav.log.total = int(d["log_total"])
    nav.log.by_code[:] = d["log_by_code"]
    nav.frame.n_unexpected_events = int(d["n_unexpected_events"])
    nav.frame.n_bad_events = int(d["n_bad_events"])
    set_timing_state(nav.timing, d["timing"], from_text)
    set_schedule_state(nav.schedule, d["schedule"], MODE_DWELL, MODE_IDLE)
    nav.nav_monitor.set_state(d["monitor"])


def catch_up(nav, k_now: int) -> None:
    """Carry a restored navigator from its checkpoint cycle to cycle `k_now` (the time the
    reset ended): prediction only, cycle by cycle (process noise as in flight), the schedule
    restarted at `k_now`. The interval's events were never seen."""
    k_now = int(k_now)
    if k_now <= nav.k:
        return                          # restored at the cycle it was built: nothing lost
    while nav.k < k_now:
        nav._predict(nav.k)
        nav.k += 1
    nav.schedule.idle()                 # a slew in progress restarts too
    nav.schedule.begin_next(nav.k, nav._grid_s(nav.k), nav.ekf.x[0:3])


def cold_start(nav, x0, P0, k_now: int, tdb_minus_tau_s: float) -> None:
    """Re-initialise a freshly built navigator at cycle `k_now` from an uplinked state
    (x0, P0 at G_k_now, the ground's TDB - tau there); direction angles back to their prior."""
    nav._initialise_filter(x0, P0)
    nav.k = nav.k_state = int(k_now)
    nav.tdb_minus_tau.value_s = float(tdb_minus_tau_s)
    nav._t_last_accept_s = nav._grid_s(nav.k)
    nav.schedule.idle()
    nav.schedule.begin_next(nav.k, nav._grid_s(nav.k), nav.ekf.x[0:3])
