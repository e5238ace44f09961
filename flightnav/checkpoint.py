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

import math
import json
import struct
import zlib

import numpy as np

from flightnav.scheduler import MODE_DWELL, MODE_IDLE, MODE_SLEW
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
MAX_COUNT = 2**63 - 1            # the counters live in int64 (numpy arrays, telemetry fields)
SYMMETRY_RTOL = 1e-9             # |P_ij - P_ji| relative to sqrt(P_ii P_jj)
AU_M = 149_597_870_700.0
R_MIN_M = 1e6                    # |r| from the SSB: inside the Sun is not a trajectory ...
R_MAX_M = 1000.0 * AU_M          # ... nor beyond 1000 AU for a mission
V_MAX_MPS = 618e3                # the solar escape speed at the Sun's surface
TDB_TAU_MAX_S = 1e3              # TDB - tau drifts ~1.6e-8 s/s: 5 s in ten years


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _count_ok(v, top: int = MAX_CYCLE) -> bool:
    return _is_int(v) and 0 <= v <= top


def _real(v) -> bool:
    """A JSON number that converts to a float64 (an int past 2^1023 would raise)."""
    return isinstance(v, float) or (_is_int(v) and abs(v) < 2**1023)


def _reals(seq) -> bool:
    return isinstance(seq, list) and all(_real(v) for v in seq)


def contents_ok(d: dict, n_filter: int, n_pulsars: int, grid_s, not_after=None) -> bool:
    """Whether a decoded state can be flown: cycle k in 0 .. MAX_CYCLE and not after cycle
    `not_after` (now), 0 <= k_state <= k, the per-cycle counters (`_NAV_INTS`, int32 in the
    navigation record, at most one a cycle) and the schedule's cycle counts integers in
    0 .. MAX_CYCLE, the event and log counters integers in 0 .. MAX_COUNT, x and P
    lists of numbers (no booleans), x finite with |r| in R_MIN_M .. R_MAX_M and |v| below
    V_MAX_MPS, P finite, symmetric (each pair to SYMMETRY_RTOL of sqrt(P_ii P_jj)) and positive
    definite (Cholesky), nis NaN or finite >= 0, TDB - tau finite and below TDB_TAU_MAX_S, the
    last accepted epoch finite, between the grid's start and the state epoch, the schedule's
    mode one of DWELL/SLEW/IDLE, its pulsar indices inside the table and its dwell counters
    non-negative integers, and the timing table's epochs finite (valid_until_s may be +-inf, not
    NaN), f0 > 0 and the red-noise level >= 0. `grid_s(k)`: the epoch of cycle k.
    Every value's type is checked before it is converted: this never raises on a dict."""
    if not all(_count_ok(d.get(name)) for name in _NAV_INTS):       # int32 in the record
        return False
    if not all(_count_ok(d.get(name), MAX_COUNT) for name in _NAV_COUNTERS):
        return False
    k, k_state = d["k"], d["k_state"]
    if k_state > k or (not_after is not None and k > int(not_after)):
        return False
    if not (isinstance(d["fault_counts"], dict) and isinstance(d["log_by_code"], list)):
        return False
    if not all(_count_ok(v, MAX_COUNT)
               for v in list(d["fault_counts"].values()) + list(d["log_by_code"])):
        return False
    if not (_reals(d["x"]) and _reals(d["P"])):
        return False
    x = np.asarray(d["x"], dtype=np.float64)
    P = np.asarray(d["P"], dtype=np.float64)
    if x.shape != (n_filter,) or P.shape != (n_filter * n_filter,):
        return False
    P = P.reshape(n_filter, n_filter)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        return False
    r, v = float(np.linalg.norm(x[0:3])), float(np.linalg.norm(x[3:6]))
    if not (R_MIN_M <= r <= R_MAX_M and v < V_MAX_MPS):
        return False
    diag = np.abs(np.diag(P))
    if not np.all(diag > 0.0):
        return False
    if np.any(np.abs(P - P.T) > SYMMETRY_RTOL * np.sqrt(np.outer(diag, diag))):
        return False
    try:
        np.linalg.cholesky(0.5 * (P + P.T))     # numpy reads one triangle: test the whole
    except np.linalg.LinAlgError:
        return False
    nis, t_accept, tdb_tau = d["nis"], d["t_last_accept_s"], d["tdb_minus_tau_s"]
    if not (_real(nis) and _real(t_accept) and _real(tdb_tau)):
        return False
    nis, t_accept, tdb_tau = float(nis), float(t_accept), float(tdb_tau)
    if not (np.isnan(nis) or (np.isfinite(nis) and nis >= 0.0)):
        return False
    if not (np.isfinite(tdb_tau) and abs(tdb_tau) < TDB_TAU_MAX_S):
        return False
    if not (np.isfinite(t_accept) and grid_s(0) - 1e-6 <= t_accept <= grid_s(k_state) + 1e-6):
        return False
    sch = d["schedule"]
    if not all(_count_ok(sch.get(name)) for name in _SCHEDULE_INTS if name != "target"):
        return False
    if not (_is_int(sch["target"]) and -1 <= sch["target"] < n_pulsars
            and sch["mode"] in (MODE_DWELL, MODE_SLEW, MODE_IDLE)
            and sch["rr"] < max(n_pulsars, 1) and len(sch["skip"]) == n_pulsars
            and sch["dwell_start_k"] <= k):                  # a dwell began by now, not later
        return False
    tm = d["timing"]
    for name in ("fit_s", "valid_from_s", "valid_until_s", "f0_hz", "red_noise_q"):
        if not (_reals(tm[name]) and len(tm[name]) == n_pulsars):
            return False
    finite = all(np.all(np.isfinite(np.asarray(tm[name], dtype=np.float64)))
                 for name in ("fit_s", "valid_from_s", "f0_hz", "red_noise_q"))
    if not (finite and not np.any(np.isnan(np.asarray(tm["valid_until_s"], dtype=np.float64)))
            and all(f > 0.0 for f in tm["f0_hz"]) and all(q >= 0.0 for q in tm["red_noise_q"])):
        return False
    # a validity window ends after it begins; suspect marks are flags; the upload sequence
    # counts up from 0; the stored upload covariances are numbers, all finite
    return (all(a <= b for a, b in zip(tm["valid_from_s"], tm["valid_until_s"]))
            and isinstance(tm.get("suspect"), list) and len(tm["suspect"]) == n_pulsars
            and all(_is_int(v) and v in (0, 1) for v in tm["suspect"])
            and _is_int(tm.get("seq")) and 0 <= tm["seq"] <= MAX_COUNT
            and _finite_nested(tm.get("cov"), 3))


def _finite_nested(v, depth: int) -> bool:
    """A list nested at most `depth` deep whose leaves are all finite real numbers."""
    if isinstance(v, list):
        return depth > 0 and all(_finite_nested(x, depth - 1) for x in v)
    return _real(v) and math.isfinite(float(v))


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
_NAV_COUNTERS = ("log_total", "n_unexpected_events", "n_bad_events")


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
