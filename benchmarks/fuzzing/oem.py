"""CCSDS OEM files (`sim.formats.oem.read_oem`, and `load_oem_trajectory`, the OEM flown as the
truth), in process: mutated KVN texts of a written cruise-like ephemeris (a circular 1 AU orbit
about the SSB, 24 hourly states with covariances, by `write_oem_states`).

Oracles for an accepted file (physical bounds for a craft in the solar system):
- states finite, epochs strictly increasing, |r| between the Sun's radius (6.96e8 m) and 1000 AU,
  speed below the escape speed at the Sun's surface (618 km/s);
- velocities agree with finite differences of positions: |dr/dt - (v_i + v_i+1)/2| <= 1e-3 |v|
  + 1 m/s per interval (for a 1 AU orbit sampled hourly the chord-velocity difference is 0.02
  m/s; an inconsistent row is a wrong file);
- velocity changes agree with the Sun's gravity (the Sun taken at the SSB: < 1e-4 m/s^2 off at
  1 AU): |v_i+1 - v_i - a dt| <= 2e-3 dt + 1 m/s per interval, twice the thrust a segment may
  carry (CCSDS 502.0-B-3: an impulsive burn ends a segment, and xnav reads one), so a burn of
  tens of m/s inside the segment (a mutation here) is a wrong file;
- values as written: where the mutated text's CENTER_NAME, REF_FRAME and TIME_SYSTEM lines are
  the written ones (SSB, ICRF, TDB: the reader then transforms nothing), every data line the
  mutation left as written (identical to a written line, present once) is read: a state at its
  epoch (the ISO TDB epoch parsed by astropy.time, to 1 us), position and velocity equal to the
  line's six numbers split by hand (CCSDS 502.0-B-3 7.7.2: epoch, x y z in km, vx vy vz in
  km/s) times 1000, to 2e-15 relative + 1e-9 m, m/s (the 15 written digits are the truth, the
  reader's km -> m product rounds once): a velocity x 1.0001 (3 m/s) or a position off by 1 km
  (7e-9 relative) is seen;
- the trajectory flown from it: at each interval's midpoint the state is finite, the position
  within |v| dt of the chord's midpoint, the speed below the bound, TDB - tau finite.
A refusal is a FormatError (InputError) with one line naming the file.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import extreme, mutate_lines, what_changed
from ephemeris.constants import AU_M, GM_SUN_M3S2
from ephemeris.errors import InputError
from ephemeris.timescales import MissionTime
from sim.formats.oem import read_oem, write_oem_states
from sim.truth.oem_trajectory import load_oem_trajectory

R_SUN_M = 6.96e8
R_MAX_M = 1000 * AU_M
V_MAX_MPS = 618e3
N_STATES = 24
STEP_S = 3600.0
T0_S = 8.5e8                     # 2026-12 TDB, seconds since J2000


def base_text(workdir: Path) -> str:
    t = T0_S + STEP_S * np.arange(N_STATES)
    w = 2 * np.pi / (365.25 * 86400)
    v = w * AU_M
    ph = w * t
    states = np.stack([AU_M * np.cos(ph), AU_M * np.sin(ph), np.zeros_like(ph),
                       -v * np.sin(ph), v * np.cos(ph), np.zeros_like(ph)], axis=1)
    cov = np.broadcast_to(np.diag([1e6] * 3 + [1e-2] * 3), (N_STATES, 6, 6))
    path = workdir / "base.oem"
    write_oem_states(path, MissionTime(t.astype(np.int64), np.zeros(N_STATES)), states, cov,
                     creation_date="2026-12-01T00:00:00.000000")
    return path.read_text()


def mutate(text: str, rng) -> str:
    lines = text.splitlines()
    op = int(rng.integers(5))
    if op == 4:
        return _burn_inside(text, rng)
    data = [i for i, ln in enumerate(lines) if ln[:1].isdigit() and "T" in ln.split()[0]]
    if op == 0 and data:                          # one number of a state row
        i = data[int(rng.integers(len(data)))]
        parts = lines[i].split()
        j = int(rng.integers(1, len(parts)))
        parts[j] = extreme(rng) if rng.random() < 0.5 else \
            repr(float(parts[j]) * float(rng.choice([1e3, 1e-3, -1.0, 1.5, 1.0001])))
        lines[i] = " ".join(parts)
        return "\n".join(lines) + "\n"
    if op == 1:                                   # the interpolation degree
        value = str(rng.choice([-1, 0, 1, 2, 3, 7, 23, 24, 1000, "x", "5.5"]))
        return text.replace("INTERPOLATION_DEGREE = 5", f"INTERPOLATION_DEGREE = {value}")
    if op == 2 and data:                          # an epoch moved
        i = data[int(rng.integers(len(data)))]
        parts = lines[i].split()
        parts[0] = str(rng.choice(["2026-12-10T00:00:00.000000", "1900-01-01T00:00:00",
                                   "2026-12-09T02:00:00.000000", "2027-13-01T00:00:00",
                                   "9999-12-31T23:59:59"]))
        lines[i] = " ".join(parts)
        return "\n".join(lines) + "\n"
    return mutate_lines(text, rng)


def _burn_inside(text: str, rng) -> str:
    """An impulsive burn of 1..100 m/s between two states (in the middle of their step): the
    velocities after it moved by dv, the positions by dv (t - t_burn) (the burn's effect on
    gravity over a day, ~1e-6 m/s^2, is far below every tolerance)."""
    lines = text.splitlines()
    data = [i for i, ln in enumerate(lines) if ln[:1].isdigit() and "T" in ln.split()[0]]
    k = int(rng.integers(1, len(data)))
    dv_mps = rng.normal(size=3)
    dv_mps *= float(rng.uniform(1.0, 100.0)) / np.linalg.norm(dv_mps)
    for j, i in enumerate(data[k:]):
        parts = lines[i].split()
        late_s = (j + 0.5) * STEP_S
        vals = [float(x) for x in parts[1:7]]
        for c in range(3):
            vals[c] += dv_mps[c] * late_s / 1e3             # km
            vals[3 + c] += dv_mps[c] / 1e3                  # km/s
        lines[i] = " ".join([parts[0]] + [f"{x:.14e}" for x in vals] + parts[7:])
    return "\n".join(lines) + "\n"


META_AS_WRITTEN = ("CENTER_NAME = SOLAR SYSTEM BARYCENTER", "REF_FRAME = ICRF",
                   "TIME_SYSTEM = TDB")
REL_TOL, ABS_TOL = 2e-15, 1e-9


def data_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln[:1].isdigit() and "T" in ln.split()[0]]


def written_states(base: str) -> dict[str, tuple[float, np.ndarray]]:
    """{data line: (TDB seconds since J2000 by astropy, the six values in m, m/s)} of the
    written text, split by hand."""
    from astropy.time import Time

    lines = data_lines(base)
    t = Time([ln.split()[0] for ln in lines], format="isot", scale="tdb") \
        - Time(2451545.0, format="jd", scale="tdb")
    return {ln: (float(s), np.array([float(x) for x in ln.split()[1:7]]) * 1e3)
            for ln, s in zip(lines, np.asarray(t.sec, np.float64))}


def values_wrong(times, xv, text: str, written: dict) -> str:
    """'' when every data line left as written is read at its epoch with its values (above)."""
    lines = text.splitlines()
    if not all(lines.count(m) == 1 for m in META_AS_WRITTEN):
        return ""
    t = times.to_seconds()
    kept = [ln for ln in data_lines(text) if ln in written and lines.count(ln) == 1]
    for ln in kept:
        ts, want = written[ln]
        hit = np.flatnonzero(np.abs(t - ts) <= 1e-6)
        if len(hit) != 1:
            return f"the state written at {ln.split()[0]} read {len(hit)} times"
        off = np.abs(xv[hit[0]] - want)
        if np.any(off > REL_TOL * np.abs(want) + ABS_TOL):
            c = int(np.argmax(off / (REL_TOL * np.abs(want) + ABS_TOL)))
            return (f"state at {ln.split()[0]}: {'x y z vx vy vz'.split()[c]} read "
                    f"{xv[hit[0], c]!r}, written {want[c]!r} (m, m/s)")
    return ""


def states_wrong(times, xv) -> str:
    t = times - times[0]
    if not np.all(np.isfinite(xv)):
        return "non-finite state"
    if np.any(np.diff(t) <= 0):
        return "epochs not increasing"
    r, v = np.linalg.norm(xv[:, :3], axis=1), np.linalg.norm(xv[:, 3:], axis=1)
    if r.min() < R_SUN_M or r.max() > R_MAX_M:
        return f"|r| {r.min():.4g}..{r.max():.4g} m outside the solar system bounds"
    if v.max() > V_MAX_MPS:
        return f"speed {v.max():.4g} m/s above the solar escape speed"
    dt = np.diff(t)[:, None]
    fd = np.diff(xv[:, :3], axis=0) / dt
    mean_v = 0.5 * (xv[1:, 3:] + xv[:-1, 3:])
    bad = np.linalg.norm(fd - mean_v, axis=1) > 1e-3 * np.linalg.norm(mean_v, axis=1) + 1.0
    if np.any(bad):
        return f"velocity disagrees with the positions' finite difference at interval {np.argmax(bad)}"
    rr = np.linalg.norm(xv[:, :3], axis=1)[:, None]
    accel = -GM_SUN_M3S2 * xv[:, :3] / rr**3
    dv_off = np.diff(xv[:, 3:], axis=0) - 0.5 * (accel[1:] + accel[:-1]) * dt
    jump = np.linalg.norm(dv_off, axis=1) > 2e-3 * dt[:, 0] + 1.0
    if np.any(jump):
        return f"velocity change unlike gravity's at interval {np.argmax(jump)} (a burn?)"
    return ""


def midpoint_wrong(traj, times, xv):
    """(what is wrong with the flown trajectory between consecutive states of one segment, or
    "", the midpoint epochs, the trajectory's velocities there): finite states, and each
    midpoint within |v| dt of the chord of its two states."""
    t = times.to_seconds()
    mid = 0.5 * (t[1:] + t[:-1])
    r, v = traj.state(mid)
    chord = 0.5 * (xv[1:, :3] + xv[:-1, :3])
    reach = np.linalg.norm(xv[1:, 3:], axis=1) * np.diff(t)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(v))):
        return "state non-finite at a midpoint", mid, v
    if np.any(np.linalg.norm(r - chord, axis=1) > reach):
        return "position at a midpoint farther than |v| dt from the chord", mid, v
    return "", mid, v


def trajectory_wrong(traj, times, xv) -> str:
    wrong, mid, v = midpoint_wrong(traj, times, xv)
    if wrong:
        return "trajectory " + wrong
    if np.linalg.norm(v, axis=1).max() > V_MAX_MPS:
        return "trajectory speed at a midpoint above the solar escape speed"
    if not np.all(np.isfinite(traj.tdb_minus_tau_s(mid))):
        return "TDB - tau non-finite"
    return ""


def judge(path: Path, reader=read_oem, flyer=load_oem_trajectory, written=None):
    """`written`: `written_states` of the unmutated text (None: values not compared)."""
    try:
        times, xv, _ = reader(path)
        why = states_wrong(times, xv)
        if not why and written is not None:
            why = values_wrong(times, xv, path.read_text(errors="replace"), written)
        if why:
            return "silently_wrong", why
        why = trajectory_wrong(flyer(path), times, xv)
    except InputError as exc:
        if "\n" in str(exc).strip() or str(path) not in str(exc):
            return "traceback", f"refusal not one line naming the file: {exc}"
        return "clear_error", ""
    except Exception as exc:  # noqa: BLE001
        return "traceback", f"{type(exc).__name__}: {exc}"
    return ("silently_wrong", why) if why else ("ran_ok", "")


def fuzz_oem(n: int, rng, workdir: Path, reader=read_oem, flyer=load_oem_trajectory) -> Tally:
    base = base_text(workdir)
    written = written_states(base)
    tally = Tally()
    path = workdir / "fuzz.oem"
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for _ in range(n):
            text = mutate(base, rng)
            path.write_text(text, errors="replace")
            cls, why = judge(path, reader, flyer, written)
            tally.add(cls, what_changed(base, text), why)
    return tally
