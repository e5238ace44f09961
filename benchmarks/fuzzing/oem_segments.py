"""Multi-segment CCSDS OEM files (`sim.truth.oem_trajectory.load_oem_trajectory`, the truth a
scenario of `[trajectory] kind = "oem"` flies; `xnav run --truth-oem` and `xnav trajectory`
write one segment per coast arc), in process, on mutated KVN texts of a three-arc trajectory:
10 hourly states per arc about the SSB near 1 AU (DE421 point masses, scipy's DOP853), split at
two impulsive burns of 5 m/s (each arc ends at the burn epoch with the state before it, the next
starts there after it), written by `write_oem_segments`.

Inputs: 45 % the single-file mutations of `benchmarks.fuzzing.oem` (a number, the degree, an
epoch, a line, a burn inside a segment); 55 % segment edits: a META block deleted (two arcs
merged), segments swapped, duplicated or deleted, a segment's epochs shifted, its metadata
changed (CENTER_NAME, REF_FRAME, TIME_SYSTEM, INTERPOLATION), its first row deleted, its
positions scaled by 1 + 1e-6, and COMMENT lines added (an equivalent file).

Oracle of an accepted file, independent of the reader (which is built on the `oem` package):
- a hand parse per CCSDS 502.0-B-3 KVN (META_START/META_STOP blocks of KEY = VALUE, data lines
  'epoch x y z vx vy vz' in km and km/s, COMMENT lines and COVARIANCE blocks skipped; astropy's
  reading of the ISO epochs in TDB) gives the same number of segments, and for an SSB / ICRF /
  TDB segment the same epochs (1 us) and states (1e-12 relative) as the reader;
- each segment physical by `benchmarks.fuzzing.oem.states_wrong` (bounds, velocities against
  finite differences, velocity changes against the Sun's gravity: a burn inside a segment is
  a wrong file);
- the segments one path: each starts at the epoch (2 us) and position (1 m) where the one before
  ends, by the hand parse;
- the trajectory flown spans the first epoch to the last (no segment dropped), at each step's
  midpoint within |v| dt of the chord of that segment's states, and at a boundary epoch answers
  the later segment's velocity (1e-3 m/s).
A COMMENT line added to the base refused is a wrong refusal. A refusal is an InputError with
one line naming the file.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from astropy.time import Time

from benchmarks.fuzzing import oem as single
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import what_changed
from ephemeris.errors import InputError
from ephemeris.timescales import MissionTime
from sim.formats.oem import write_oem_segments

N_ARCS = 3
N_PER_ARC = 10
STEP_S = 3600.0
T0_S = 8.5e8
BURN_MPS = 5.0
J2000 = Time(2451545.0, format="jd", scale="tdb")


def base_text(workdir: Path) -> str:
    """The three-arc OEM (see module)."""
    from scipy.integrate import solve_ivp

    from sim.formats.oem import point_mass_gravity

    def rhs(t, y):
        return np.concatenate([y[3:], point_mass_gravity(np.array([t]), y[None, :3])[0]])

    w = 2 * np.pi / (365.25 * 86400)
    ph = w * T0_S
    y = np.array([single.AU_M * np.cos(ph), single.AU_M * np.sin(ph), 0.0,
                  -w * single.AU_M * np.sin(ph), w * single.AU_M * np.cos(ph), 0.0])
    segs, t0 = [], T0_S
    burn = np.array([0.6, 0.8, 0.0]) * BURN_MPS
    for arc in range(N_ARCS):
        t = t0 + STEP_S * np.arange(N_PER_ARC)
        sol = solve_ivp(rhs, (t[0], t[-1]), y, method="DOP853", t_eval=t, rtol=1e-12,
                        atol=1e-6)
        xv = sol.y.T
        segs.append((MissionTime(t.astype(np.int64), np.zeros(len(t))), xv))
        y = xv[-1].copy()
        y[3:] += burn
        t0 = t[-1]
    path = workdir / "base_segments.oem"
    write_oem_segments(path, segs, creation_date="2026-12-01T00:00:00.000000")
    return path.read_text()


def hand_parse(text: str) -> list:
    """[(metadata dict, epochs Time, states (N, 6) km, km/s), ...] per CCSDS 502.0-B-3 KVN;
    raises ValueError on a line it cannot place."""
    segs, meta, rows, state = [], None, [], "header"
    for line in text.splitlines():
        s = line.strip()
        if not s or s.startswith("COMMENT"):
            continue
        if s == "META_START":
            if meta is not None:
                segs.append((meta, rows))
            meta, rows, state = {}, [], "meta"
        elif s == "META_STOP":
            state = "data"
        elif s == "COVARIANCE_START":
            state = "cov"
        elif s == "COVARIANCE_STOP":
            state = "data"
        elif state == "meta":
            key, eq, value = s.partition("=")
            if not eq:
                raise ValueError(f"metadata line {s!r}")
            meta[key.strip()] = value.strip()
        elif state == "data":
            parts = s.split()
            if len(parts) not in (7, 10):
                raise ValueError(f"data line {s!r}")
            rows.append((parts[0], [float(x) for x in parts[1:7]]))
        elif state == "header":
            if "=" not in s:
                raise ValueError(f"header line {s!r}")
    if meta is not None:
        segs.append((meta, rows))
    out = []
    for meta, rows in segs:
        if not rows:
            raise ValueError("a segment without data")
        epochs = Time([r[0] for r in rows], format="isot", scale="tdb")
        out.append((meta, epochs, np.array([r[1] for r in rows])))
    return out


def _plain(meta: dict) -> bool:
    return (meta.get("CENTER_NAME", "").upper() == "SOLAR SYSTEM BARYCENTER"
            and meta.get("REF_FRAME", "").upper() == "ICRF"
            and meta.get("TIME_SYSTEM", "").upper() == "TDB")


def _blocks(text: str):
    """(header lines, [segment lines, ...]) split at META_START."""
    lines = text.splitlines()
    starts = [i for i, ln in enumerate(lines) if ln.strip() == "META_START"]
    return lines[:starts[0]], [lines[a:b] for a, b in zip(starts, starts[1:] + [len(lines)])]


def _join(head, segs) -> str:
    return "\n".join(head + [ln for s in segs for ln in s]) + "\n"


def _data_idx(seg):
    return [i for i, ln in enumerate(seg) if ln[:1].isdigit() and "T" in ln.split()[0]]


def mutate_segments(text: str, rng) -> tuple[str, bool]:
    """(mutated text, equivalent to the base?)."""
    head, segs = _blocks(text)
    k = int(rng.integers(len(segs)))
    op = int(rng.integers(10))
    if op == 0 and k > 0:                                # META block deleted: arcs merged
        seg = segs[k]
        stop = next(i for i, ln in enumerate(seg) if ln.strip() == "META_STOP")
        segs[k] = seg[stop + 1:]
    elif op == 1 and len(segs) > 1:                      # two segments swapped
        j = (k + 1) % len(segs)
        segs[k], segs[j] = segs[j], segs[k]
    elif op == 2:                                        # a segment duplicated
        segs.insert(k, list(segs[k]))
    elif op == 3 and len(segs) > 1:                      # a segment deleted
        del segs[k]
    elif op == 4:                                        # a segment's epochs shifted
        dt = float(rng.choice([1e-6, 1.0, 3600.0, -3600.0, 86400.0]))
        seg = segs[k]
        for i in _data_idx(seg):
            parts = seg[i].split()
            t = Time(parts[0], format="isot", scale="tdb") + dt / 86400.0
            t.precision = 6
            seg[i] = " ".join([t.isot] + parts[1:])
    elif op == 5:                                        # its metadata
        key, value = [("CENTER_NAME", "SUN"), ("CENTER_NAME", "EARTH"), ("REF_FRAME", "EME2000"),
                      ("REF_FRAME", "ITRF"), ("TIME_SYSTEM", "UTC"), ("TIME_SYSTEM", "TT"),
                      ("INTERPOLATION", "HERMITE"), ("INTERPOLATION_DEGREE", "1")][
            int(rng.integers(8))]
        segs[k] = [f"{key} = {value}" if ln.split("=")[0].strip() == key else ln
                   for ln in segs[k]]
    elif op == 6:                                        # its first row deleted
        del segs[k][_data_idx(segs[k])[0]]
    elif op == 7:                                        # its positions scaled by 1 + 1e-6
        seg = segs[k]
        for i in _data_idx(seg):
            parts = seg[i].split()
            seg[i] = " ".join([parts[0]] + [f"{float(x) * (1 + 1e-6):.14e}" for x in parts[1:4]]
                              + parts[4:])
    else:                                                # COMMENT lines: the same file
        seg = segs[k]
        where = int(rng.integers(1, len(seg)))
        seg.insert(where, "COMMENT fuzz: a comment changes nothing")
        return _join(head, segs), True
    return _join(head, segs), False


def flown_wrong(traj, ours) -> str:
    t_first = float(ours[0][0].to_seconds()[0])
    t_last = float(ours[-1][0].to_seconds()[-1])
    if abs(traj.t_start_s - t_first) > 1e-5 or abs(traj.t_end_s - t_last) > 1e-5:
        return (f"trajectory spans {traj.t_start_s}..{traj.t_end_s} s, the segments "
                f"{t_first}..{t_last} s (a segment dropped?)")
    for k, (times, xv, _) in enumerate(ours):
        wrong, _, _ = single.midpoint_wrong(traj, times, xv)
        if wrong:
            return f"segment {k + 1}: {wrong}"
        if k > 0:
            _, v_b = traj.state(times.to_seconds()[:1])
            if np.linalg.norm(v_b[0] - xv[0, 3:]) > 1e-3:
                return (f"at the start of segment {k + 1} the trajectory's velocity is "
                        f"{np.linalg.norm(v_b[0] - xv[0, 3:]):.3g} m/s from the segment's")
    if not np.all(np.isfinite(traj.tdb_minus_tau_s(np.array([t_first, t_last])))):
        return "TDB - tau non-finite"
    return ""


def accepted_wrong(path: Path, text: str, traj, ours, tally: Tally) -> str:
    for k, (times, xv, _) in enumerate(ours):
        why = single.states_wrong(times - times[0], xv)
        if why:
            return f"segment {k + 1}: {why}"
    try:
        hand = hand_parse(text)
    except ValueError:
        tally.extra["segments_hand_parse_failed"] += 1
        hand = None
    if hand is not None:
        if len(hand) != len(ours):
            return f"{len(ours)} segments read, {len(hand)} in the file"
        for k, ((meta, epochs, kv), (times, xv, _)) in enumerate(zip(hand, ours)):
            if not _plain(meta):
                continue
            if len(kv) != len(xv):
                return f"segment {k + 1}: {len(xv)} states read, {len(kv)} in the file"
            t_hand = (epochs - J2000).sec
            if np.max(np.abs(t_hand - times.to_seconds())) > 1e-6:
                return f"segment {k + 1}: epochs differ from the file's"
            if not np.allclose(xv, kv * 1e3, rtol=1e-12, atol=0.0):
                return f"segment {k + 1}: states differ from the file's"
        for k in range(1, len(hand)):
            (_, e0, s0), (_, e1, s1) = hand[k - 1], hand[k]
            gap = float((e1[0] - e0[-1]).sec)
            jump = float(np.linalg.norm(s1[0, :3] - s0[-1, :3]) * 1e3)
            if abs(gap) > 2e-6 or jump > 1.0:
                return f"segment {k + 1} starts {gap:.3g} s and {jump:.3g} m from segment {k}'s end"
    return flown_wrong(traj, ours)


def judge(path: Path, text: str, equivalent: bool, tally: Tally):
    from sim.formats.oem import read_oem_segments
    from sim.truth.oem_trajectory import load_oem_trajectory

    try:
        traj = load_oem_trajectory(path)
        ours = read_oem_segments(path)
    except InputError as exc:
        if "\n" in str(exc).strip() or str(path) not in str(exc):
            return "traceback", f"refusal not one line naming the file: {exc}"
        if equivalent:
            return "wrong_refusal", f"a COMMENT line added: {exc}"
        return "clear_error", ""
    except Exception as exc:  # noqa: BLE001
        return "traceback", f"{type(exc).__name__}: {exc}"
    why = accepted_wrong(path, text, traj, ours, tally)
    return ("silently_wrong", why) if why else ("ran_ok", "")


def fuzz_oem_segments(n: int, rng, workdir: Path) -> Tally:
    import logging

    base = base_text(workdir)
    tally = Tally()
    path = workdir / "fuzz_segments.oem"
    log = logging.getLogger("xnav.truth")
    level = log.level
    log.setLevel(logging.ERROR)            # the coast warnings of mutated files: not our output
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for _ in range(n):
                if rng.random() < 0.45:
                    text, equivalent = single.mutate(base, rng), False
                else:
                    text, equivalent = mutate_segments(base, rng)
                path.write_text(text, errors="replace")
                cls, why = judge(path, text, equivalent, tally)
                tally.add(cls, what_changed(base, text), why)
    finally:
        log.setLevel(level)
    return tally
