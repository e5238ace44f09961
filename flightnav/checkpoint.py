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
from flightnav.status import CheckpointStatus, SuspectReason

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


# 1-sigma limits of the states a filter can hold, sqrt(P_ii) (first index, last + 1, lowest,
# highest). Not the a priori: a coast grows P past it legitimately (0.01 m/s over 200 days is
# 170 km against a 10 km start). Highest: an uncertainty wider than the whole region the state
# may occupy (|r| <= R_MAX_M, |v| < V_MAX_MPS, a clock off by more than TDB_TAU_MAX_S, a
# fractional frequency error of 1e-3 where flight oscillators are ~1e-6) carries no estimate, and
# 1e300 overflows H P H^T. Lowest: a millimetre in range (and c x clock bias, measured with it)
# is 3000 x finer than c x 10 ns = 3 m, the best dwell TOA of any X-ray pulsar, and the process
# noise adds more every cycle; 1 nm/s in speed is below what a 1 mm position over a year of arc
# gives; 1e-300 underflows. Every limit sits orders of magnitude outside what a run reaches.
C_MPS = 299_792_458.0
SIGMA_LIMITS = ((0, 3, 1e-3, R_MAX_M),                  # position, m
                (3, 6, 1e-9, V_MAX_MPS),                # velocity, m/s
                (6, 7, 1e-3, C_MPS * TDB_TAU_MAX_S),    # c x clock bias, m
                (7, 8, 1e-9, C_MPS * 1e-3))             # c x clock drift, m/s
# the rest, the SRP scale (order 1) and the direction angles (rad, catalogue errors ~1e-10):
# a sigma of 100 says nothing of either; 1e-50 is far below any and far above underflow
OTHER_SIGMA = (1e-50, 100.0)
_SUSPECT_MARKS = frozenset(int(v) for v in SuspectReason)


def contents_ok(d: dict, n_filter: int, n_pulsars: int, grid_s, not_after=None,
                capacity=None) -> bool:
    """Whether a decoded state can be flown: cycle k in 0 .. MAX_CYCLE and not after cycle
    `not_after` (now), 0 <= k_state <= k, the per-cycle counters (`_NAV_INTS`, int32 in the
    navigation record, at most one a cycle) and the schedule's cycle counts integers in
    0 .. MAX_CYCLE, the event and log counters integers in 0 .. MAX_COUNT, `last_fault` a text,
    x and P lists of numbers (no booleans), x finite with |r| in R_MIN_M .. R_MAX_M and |v|
    below V_MAX_MPS, P finite, symmetric (each pair to SYMMETRY_RTOL of sqrt(P_ii P_jj)),
    positive definite (Cholesky) and each sigma inside SIGMA_LIMITS / OTHER_SIGMA, nis NaN or
    finite >= 0, TDB - tau finite and below TDB_TAU_MAX_S, the last accepted epoch finite,
    between the grid's start and the state epoch, the schedule's mode one of DWELL/SLEW/IDLE,
    its pulsar indices inside the table and its dwell counters non-negative integers, the
    fault monitor's and the timing table's lists exactly the table's shape (one entry a pulsar,
    `capacity` pending slots each: a shorter list would broadcast or leave a pulsar without an
    entry), a model text exactly where a model is marked, the table's epochs finite
    (valid_until_s may be +-inf, not NaN), f0 > 0 and the red-noise level >= 0. `grid_s(k)`:
    the epoch of cycle k. Every value's type is checked before it is converted: this never
    raises on a dict."""
    return (_counters_ok(d, not_after) and _estimate_ok(d["x"], d["P"], n_filter)
            and _scalars_ok(d, grid_s) and _schedule_ok(d["schedule"], n_pulsars, d["k"])
            and _monitor_ok(d["monitor"], n_pulsars)
            and _timing_ok(d["timing"], n_pulsars, capacity))


def _counters_ok(d: dict, not_after) -> bool:
    if not all(_count_ok(d.get(name)) for name in _NAV_INTS):       # int32 in the record
        return False
    if not all(_count_ok(d.get(name), MAX_COUNT) for name in _NAV_COUNTERS):
        return False
    k, k_state = d["k"], d["k_state"]
    if k_state > k or (not_after is not None and k > int(not_after)):
        return False
    if not (isinstance(d["fault_counts"], dict) and isinstance(d["log_by_code"], list)
            and isinstance(d.get("last_fault"), str)):              # "Type: message"
        return False
    return all(_count_ok(v, MAX_COUNT)
               for v in list(d["fault_counts"].values()) + list(d["log_by_code"]))


def _estimate_ok(x, P, n_filter: int) -> bool:
    if not (_reals(x) and _reals(P)):
        return False
    x = np.asarray(x, dtype=np.float64)
    P = np.asarray(P, dtype=np.float64)
    if x.shape != (n_filter,) or P.shape != (n_filter * n_filter,):
        return False
    P = P.reshape(n_filter, n_filter)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        return False
    r, v = float(np.linalg.norm(x[0:3])), float(np.linalg.norm(x[3:6]))
    if not (R_MIN_M <= r <= R_MAX_M and v < V_MAX_MPS):
        return False
    diag = np.diag(P)
    lo, hi = np.full(n_filter, OTHER_SIGMA[0]), np.full(n_filter, OTHER_SIGMA[1])
    for i0, i1, s_lo, s_hi in SIGMA_LIMITS:
        lo[i0:i1], hi[i0:i1] = s_lo, s_hi
    if not np.all((diag >= lo * lo) & (diag <= hi * hi)):          # also P_ii > 0
        return False
    if np.any(np.abs(P - P.T) > SYMMETRY_RTOL * np.sqrt(np.outer(diag, diag))):
        return False
    try:
        np.linalg.cholesky(0.5 * (P + P.T))     # numpy reads one triangle: test the whole
    except np.linalg.LinAlgError:
        return False
    return True


def _scalars_ok(d: dict, grid_s) -> bool:
    nis, t_accept, tdb_tau = d["nis"], d["t_last_accept_s"], d["tdb_minus_tau_s"]
    if not (_real(nis) and _real(t_accept) and _real(tdb_tau)):
        return False
    nis, t_accept, tdb_tau = float(nis), float(t_accept), float(tdb_tau)
    if not (np.isnan(nis) or (np.isfinite(nis) and nis >= 0.0)):   # NaN: no measurement yet
        return False
    if not (np.isfinite(tdb_tau) and abs(tdb_tau) < TDB_TAU_MAX_S):
        return False
    return bool(np.isfinite(t_accept)
                and grid_s(0) - 1e-6 <= t_accept <= grid_s(d["k_state"]) + 1e-6)


def _schedule_ok(sch: dict, n_pulsars: int, k: int) -> bool:
    if not all(_count_ok(sch.get(name)) for name in _SCHEDULE_INTS if name != "target"):
        return False
    return (_is_int(sch["target"]) and -1 <= sch["target"] < n_pulsars
            and sch["mode"] in (MODE_DWELL, MODE_SLEW, MODE_IDLE)
            and sch["rr"] < max(n_pulsars, 1) and _shaped(sch["skip"], (n_pulsars,), _is_bool)
            and isinstance(sch.get("suspended"), bool)
            and sch["dwell_start_k"] <= k)                   # a dwell began by now, not later


def _monitor_ok(mon: dict, n_pulsars: int) -> bool:
    return (_count_ok(mon.get("run")) and _count_ok(mon.get("n_faults"))
            and _shaped(mon.get("in_run"), (n_pulsars,), _is_bool)
            and _real(mon.get("last_fault_s")) and not math.isinf(float(mon["last_fault_s"])))


def _timing_ok(tm: dict, n: int, capacity) -> bool:
    used = tm.get("p_used")
    if capacity is None:                # the table's pending slots: the first row's length
        capacity = len(used[0]) if isinstance(used, list) and used and \
            isinstance(used[0], list) else 0
    cap = int(capacity)
    shapes = {"has_model": ((n,), _is_bool), "model": ((n,), _text_or_none),
              "fit_s": ((n,), _real), "valid_from_s": ((n,), _real),
              "valid_until_s": ((n,), _real), "suspect": ((n,), _is_int),
              "consecutive_rejections": ((n,), _count_ok), "last_glitch_s": ((n,), _real),
              "n_applied": ((n,), _count_ok), "has_cov": ((n,), _is_bool),
              "cov": ((n, 3, 3), _finite_real), "red_noise_q": ((n,), _real),
              "f0_hz": ((n,), _real), "p_used": ((n, cap), _is_bool),
              "p_model": ((n, cap), _text_or_none), "p_fit_s": ((n, cap), _finite_real),
              "p_from_s": ((n, cap), _finite_real), "p_until_s": ((n, cap), _finite_real),
              "p_seq": ((n, cap), _count_ok), "p_has_cov": ((n, cap), _is_bool),
              "p_cov": ((n, cap, 3, 3), _finite_real), "p_q": ((n, cap), _finite_real)}
    if not all(_shaped(tm.get(name), shape, leaf) for name, (shape, leaf) in shapes.items()):
        return False
    # a model text exactly where the table marks a model (current and pending)
    if any(h != (m is not None) for h, m in zip(tm["has_model"], tm["model"])):
        return False
    if any(u and m is None for row_u, row_m in zip(used, tm["p_model"])
           for u, m in zip(row_u, row_m)):
        return False
    finite = all(math.isfinite(float(v)) for name in ("fit_s", "valid_from_s", "f0_hz",
                                                       "red_noise_q") for v in tm[name])
    if not (finite and not any(math.isnan(float(v)) for v in tm["valid_until_s"])
            and not any(math.isnan(float(v)) for v in tm["last_glitch_s"])
            and all(f > 0.0 for f in tm["f0_hz"]) and all(q >= 0.0 for q in tm["red_noise_q"])
            and all(q >= 0.0 for row in tm["p_q"] for q in row)):
        return False
    # a validity window ends after it begins; a suspect mark is a SuspectReason (NONE, GLITCH or
    # REJECTIONS: 2 is a run of gate rejections, a state the flight writes); the upload
    # sequence counts up from 0
    return (all(a <= b for a, b in zip(tm["valid_from_s"], tm["valid_until_s"]))
            and all(v in _SUSPECT_MARKS for v in tm["suspect"])
            and _is_int(tm.get("seq")) and 0 <= tm["seq"] <= MAX_COUNT)


def _is_bool(v) -> bool:
    return isinstance(v, bool)


def _text_or_none(v) -> bool:
    return v is None or isinstance(v, str)


def _finite_real(v) -> bool:
    return _real(v) and math.isfinite(float(v))


def _shaped(v, shape, leaf) -> bool:
    """`v` a list nested exactly `shape` (lengths, outermost first) with every leaf `leaf`."""
    if not shape:
        return leaf(v)
    return (isinstance(v, list) and len(v) == shape[0]
            and all(_shaped(x, shape[1:], leaf) for x in v))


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


def parse_models(d: dict, from_text):
    """The timing table's model texts parsed, (current, pending), or None when a text does not
    parse (TimingModel refuses it) or its F0 is not the table's stated F0 (f0_hz is the model's
    own F0 wherever the upload carried a covariance): impossible contents, found before anything
    is written into the navigator."""
    try:
        models = [from_text(t) if t is not None else None for t in d["model"]]
        pending = [[from_text(t) if t is not None else None for t in row] for row in d["p_model"]]
    except (ValueError, TypeError, KeyError, OverflowError, ZeroDivisionError):
        return None
    for m, stated, f0 in zip(models, d["has_cov"], d["f0_hz"]):
        if stated and m is not None and float(m.f0_hz) != float(f0):
            return None
    return models, pending


def set_timing_state(tm, d: dict, parsed) -> None:
    """Write the table; `parsed`: `parse_models(d, ...)`, checked by `contents_ok` to be the
    table's shape."""
    tm.model = list(parsed[0])
    tm.has_model[:] = d["has_model"]
    for name in ("fit_s", "valid_from_s", "valid_until_s", "suspect", "consecutive_rejections",
                 "last_glitch_s", "n_applied", "has_cov", "cov", "red_noise_q", "f0_hz"):
        getattr(tm, name)[:] = d[name]
    tm._p_used[:] = d["p_used"]
    tm._p_model = [list(row) for row in parsed[1]]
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


def set_navigator_state(nav, d: dict, parsed) -> None:
    """Write a decoded state into a freshly built navigator (same load document); `parsed`:
    `parse_models(d["timing"], ...)`."""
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
    set_timing_state(nav.timing, d["timing"], parsed)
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
