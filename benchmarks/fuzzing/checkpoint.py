"""Navigator checkpoints (`flightnav.checkpoint`, `Navigator.restore`), in process: blobs of a
real navigator (the `short_consistency` load document, stepped a few cycles) whose JSON contents
are mutated and then sealed again with a valid header and CRC32, so that only the contents'
checks stand between the blob and the filter.

Oracle, a statement of what a restorable state is, written here from the physics and the
blob's meaning, not from the restore code:
- cycle counters k, k_state: integers, 0 <= k_state <= k < 2^31 (a cycle index counts up
  from 0; the filter epoch is not ahead of the clock);
- every event, dwell, fault and log counter a non-negative integer: below 2^31 for the ones
  that count at most one a cycle (dwells, acceptances, rejections, restores: int32 in the
  navigation record, and bounded by k < 2^31 anyway), below 2^63 for the event and log
  counters (int64 in flight: 10^30 cannot have been counted);
- x finite, |r| between 1e6 m and 1000 AU from the SSB, |v| below 618 km/s (the solar escape
  speed at the Sun's surface); P finite, symmetric (each pair to 1e-9 of sqrt(P_ii P_jj)) and
  positive definite (numpy's Cholesky of its symmetric part), each 1-sigma (sqrt P_ii) a state a
  filter can hold: position 1 mm .. 1000 AU and c x clock bias 1 mm .. c x 1000 s (the best dwell
  TOA of any X-ray pulsar, 10 ns, is 3 m of range; wider than the region a state may occupy is
  no estimate), velocity and c x clock drift 1 nm/s .. 618 km/s and .. c x 1e-3 (a fractional
  frequency error of 1e-3), the SRP scale and direction angles 1e-50 .. 100 (order 1, and rad);
- last_fault a text ("Type: message"); the timing table one model entry per pulsar, a text
  exactly where has_model marks one; a suspect mark 0, 1 or 2 (none, glitch, rejections);
- nis NaN (no measurement yet) or finite >= 0; TDB - tau finite and below 1e3 s in size (its
  rate is ~1.6e-8: 5 s over a ten-year mission); t_last_accept_s finite and a grid epoch
  between the grid's start and the state epoch (it is only ever set to such an epoch: an
  acceptance before the mission began is impossible, and its age drives the coast check);
- schedule: mode one of DWELL/SLEW/IDLE (0, 1, 2), target -1 .. n_pulsars - 1, rr (the next pulsar
  of the round robin, an index: always set to (i + 1) % n) in 0 .. n_pulsars - 1, and the
  dwell counters (cycle counts and a cycle index, bounded like k) in 0 .. 2^31 - 1.
A valid state must be restored (OK) and then step without raising, its estimate finite; an
invalid one must be refused by status (not restored). Restore and step raising: traceback.
"""

from __future__ import annotations

import copy
import json
import math
import struct
import zlib

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from flightnav import checkpoint as ck
from flightnav.status import CheckpointStatus

AU_M = 149_597_870_700.0
CYCLE_COUNTERS = ("last_dwell_events", "n_accepted", "n_rejected", "n_dwells",
                  "n_internal_faults", "n_restores", "n_cold_starts")
EVENT_COUNTERS = ("log_total", "n_unexpected_events", "n_bad_events")
COUNTERS = CYCLE_COUNTERS + EVENT_COUNTERS
SCALARS = ("k", "k_state", "nis", "tdb_minus_tau_s", "t_last_accept_s") + COUNTERS
VALUES = [-5, -1, 0, 1, 2**31, 2**62, 10**30, float("nan"), float("inf"), -float("inf"), 1e300,
          -1e300, 1e-300, 0.5, "x", None, [1], True]


class NoEvents:
    """An event source that delivers nothing."""

    def read_events(self, out):
        return 0


def navigator_and_blob(n_steps: int = 5):
    from sim.ground.flight_load import flight_load, make_navigator
    from sim.scenario import schema as scenario
    from sim.scenario.specs import ground_spec, truth_spec
    from sim.truth.world import build_world

    scn = scenario.load("short_consistency").replace(scenario={"days": 2.0})
    doc = json.loads(json.dumps(flight_load(ground_spec(scn), build_world(truth_spec(scn)))))
    nav = make_navigator(doc)
    for _ in range(n_steps):
        nav.step(NoEvents())
    return make_navigator(doc), nav.checkpoint()


def reseal(blob: bytes, state: dict) -> bytes:
    """The blob with its payload replaced by `state`, header length and CRC32 made valid."""
    payload = json.dumps(state, separators=(",", ":")).encode("utf-8")
    magic, version, n_f, _, p_crc, c_crc = struct.unpack_from(">4sHHIII", blob, 0)
    head = struct.pack(">4sHHIII", magic, version, n_f, len(payload), p_crc, c_crc)
    body = head + payload
    return body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def mutate(state: dict, rng) -> tuple[dict, str]:
    s = copy.deepcopy(state)
    op = int(rng.integers(6))
    small = rng.random() < 0.25                  # a small change that keeps the state valid
    if op == 0:
        key = SCALARS[int(rng.integers(len(SCALARS)))]
        old = s[key]
        if small and isinstance(old, (int, float)) and math.isfinite(old):
            s[key] = old + 1 if isinstance(old, int) else old * (1 + 1e-9)
        else:
            s[key] = VALUES[int(rng.integers(len(VALUES)))]
        return s, f"{key}: {old!r} -> {s[key]!r}"
    if op in (1, 2):
        key = "x" if op == 1 else "P"
        i = int(rng.integers(len(s[key])))
        old = s[key][i]
        s[key][i] = old * (1 + 1e-9) if small else VALUES[int(rng.integers(len(VALUES)))]
        return s, f"{key}[{i}]: {old!r} -> {s[key][i]!r}"
    if op == 3:
        key = ("mode", "target", "left", "rr", "dwell_start_k", "dwell_cycle")[int(rng.integers(6))]
        old = s["schedule"][key]
        s["schedule"][key] = VALUES[int(rng.integers(len(VALUES)))]
        return s, f"schedule.{key}: {old!r} -> {s['schedule'][key]!r}"
    if op == 4:
        return _mutate_whole(s, rng)
    key = ("fit_s", "valid_from_s", "valid_until_s", "f0_hz", "red_noise_q")[int(rng.integers(5))]
    old = s["timing"][key][0]
    s["timing"][key][0] = VALUES[int(rng.integers(len(VALUES)))]
    return s, f"timing.{key}[0]: {old!r} -> {s['timing'][key][0]!r}"


P_FACTORS = [1e300, 1e-300, 1e4, 1e-4, 1e-12, 1e12]


def _mutate_whole(s: dict, rng) -> tuple[dict, str]:
    """A whole part replaced: P by a multiple of its own or of I, the model list shortened or
    emptied, last_fault by another JSON value, a suspect mark by 0..3."""
    what = int(rng.integers(5))
    f = P_FACTORS[int(rng.integers(len(P_FACTORS)))]
    if what == 0:
        s["P"] = [f * v for v in s["P"]]
        return s, f"P *= {f:g}"
    if what == 1:
        n = int(round(len(s["P"]) ** 0.5))
        s["P"] = (np.eye(n) * f).reshape(-1).tolist()
        return s, f"P = {f:g} I"
    if what == 2:
        s["timing"]["model"] = s["timing"]["model"][:int(rng.integers(len(s["timing"]["model"])))]
        return s, f"timing.model shortened to {len(s['timing']['model'])}"
    if what == 3:
        s["last_fault"] = VALUES[int(rng.integers(len(VALUES)))]
        return s, f"last_fault -> {s['last_fault']!r}"
    s["timing"]["suspect"][0] = int(rng.integers(4))
    return s, f"timing.suspect[0] -> {s['timing']['suspect'][0]}"


# 1-sigma bounds per state (first index, last + 1, lowest, highest), the module's statement
C_MPS = 299_792_458.0
SIGMA_BOUNDS = ((0, 3, 1e-3, 1000 * AU_M), (3, 6, 1e-9, 618e3), (6, 7, 1e-3, C_MPS * 1e3),
                (7, 8, 1e-9, C_MPS * 1e-3))


def _sigmas_ok(P) -> bool:
    sig = np.sqrt(np.abs(np.diag(P)))
    lo, hi = np.full(sig.size, 1e-50), np.full(sig.size, 100.0)
    for i0, i1, a, b in SIGMA_BOUNDS:
        lo[i0:i1], hi[i0:i1] = a, b
    return bool(np.all(np.diag(P) > 0) and np.all((sig >= lo) & (sig <= hi)))


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def invalid_reason(s: dict, n_filter: int, n_pulsars: int, t_window=None) -> str:
    """'' when the state is restorable by the module's statement, else why not; `t_window`:
    (grid start, state epoch) in s, the bounds of t_last_accept_s."""
    if not (_int(s["k"]) and _int(s["k_state"]) and 0 <= s["k_state"] <= s["k"] < 2**31):
        return "cycle counters"
    if not (all(_int(s[c]) and 0 <= s[c] < 2**31 for c in CYCLE_COUNTERS)
            and all(_int(s[c]) and 0 <= s[c] < 2**63 for c in EVENT_COUNTERS)):
        return "a counter"
    x, P = s["x"], s["P"]
    if not (len(x) == n_filter and len(P) == n_filter * n_filter and all(map(_num, x + P))):
        return "x/P shape or type"
    x, P = np.array(x, float), np.array(P, float).reshape(n_filter, n_filter)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        return "x/P non-finite"
    if not (1e6 <= np.linalg.norm(x[:3]) <= 1000 * AU_M and np.linalg.norm(x[3:6]) < 618e3):
        return "position/velocity unphysical"
    scale = np.sqrt(np.abs(np.outer(np.diag(P), np.diag(P))))
    if np.any(np.abs(P - P.T) > 1e-9 * scale):           # a correlation off by > 1e-9
        return "P not symmetric"
    try:
        np.linalg.cholesky(0.5 * (P + P.T))     # numpy reads one triangle: test the whole
    except np.linalg.LinAlgError:
        return "P not positive definite"
    if not _sigmas_ok(P):
        return "a sigma no filter holds"
    if not isinstance(s["last_fault"], str):
        return "last_fault not a text"
    nis = s["nis"]
    if not (_num(nis) and (math.isnan(nis) or (math.isfinite(nis) and nis >= 0))):
        return "nis"
    if not (_num(s["tdb_minus_tau_s"]) and math.isfinite(s["tdb_minus_tau_s"])
            and abs(s["tdb_minus_tau_s"]) < 1e3):
        return "TDB - tau"
    if not (_num(s["t_last_accept_s"]) and math.isfinite(s["t_last_accept_s"])):
        return "t_last_accept_s"
    if t_window is not None and not (t_window[0] - 1e-6 <= s["t_last_accept_s"]
                                     <= t_window[1] + 1e-6):
        return "t_last_accept_s"
    sch = s["schedule"]
    if not (sch["mode"] in (0, 1, 2) and _int(sch["mode"]) and _int(sch["target"])
            and -1 <= sch["target"] < n_pulsars and all(
                _int(sch[k]) and 0 <= sch[k] < 2**31
                for k in ("left", "rr", "dwell_start_k", "dwell_cycle"))
            and sch["rr"] < max(n_pulsars, 1)
            and (not _int(s["k"]) or sch["dwell_start_k"] <= s["k"])):   # a dwell began by now
        return "schedule"
    tm = s["timing"]
    if not (len(tm["model"]) == n_pulsars
            and all((m is not None) == h for m, h in zip(tm["model"], tm["has_model"]))):
        return "timing table shape"
    if tm["suspect"][0] not in (0, 1, 2):
        return "suspect mark"
    if not all(_num(tm[k][0]) and math.isfinite(tm[k][0])
               for k in ("fit_s", "valid_from_s", "f0_hz", "red_noise_q")):
        return "timing table value"
    if not (tm["f0_hz"][0] > 0 and tm["red_noise_q"][0] >= 0):
        return "timing table value"
    if not (_num(tm["valid_until_s"][0]) and not math.isnan(tm["valid_until_s"][0])):
        return "timing window"
    if tm["valid_from_s"][0] > tm["valid_until_s"][0]:       # a window ends after it begins
        return "timing window"
    return ""


def fuzz_checkpoints(n: int, rng, navigator=None, blob=None) -> Tally:
    if navigator is None:
        navigator, blob = navigator_and_blob()
    nav0 = navigator
    status, state = ck.decode(blob, nav0.n_filter, nav0.pulsar_names, nav0.config)
    assert status == CheckpointStatus.OK
    tally = Tally()
    n_pulsars = len(nav0.pulsar_names)
    with np.errstate(all="ignore"):
        for _ in range(n):
            s, what = mutate(state, rng)
            k_state = s["k_state"] if _int(s["k_state"]) and 0 <= s["k_state"] < 2**31 else 0
            why_invalid = invalid_reason(s, nav0.n_filter, n_pulsars,
                                         (nav0._grid_s(0), nav0._grid_s(k_state)))
            nav = nav0              # one navigator: every restore overwrites the whole state
            try:
                got = nav.restore(reseal(blob, s))
                if got == CheckpointStatus.OK:
                    rec = nav.step(NoEvents())
                    finite = bool(np.all(np.isfinite(rec["x"])))
            except Exception as exc:  # noqa: BLE001 -- flight code must not raise
                tally.add("traceback", what, f"{type(exc).__name__}: {exc}")
                continue
            if got != CheckpointStatus.OK:
                if why_invalid:
                    tally.add("clear_error")
                else:
                    tally.add("wrong_refusal", what, f"valid state refused: status {got}")
            elif why_invalid:
                tally.add("silently_wrong", what, f"restored although invalid: {why_invalid}")
            elif not finite:
                tally.add("silently_wrong", what, "restored, then a non-finite estimate")
            else:
                tally.add("ran_ok")
    return tally
