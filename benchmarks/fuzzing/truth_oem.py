"""`xnav run short_consistency --truth-oem FILE` (the truth's trajectory written as a CCSDS
OEM), in process (`inproc`): seeded --days (0.3 .. 0.6) and --seed, and the --truth-oem path
fuzzed: 55 % ordinary (a new name, an existing file, a relative path, spaces and non-ASCII in
the name, inside --out under another name), 45 % hostile (one of the run's own products in
--out, a PNG name there, the --record file, the scenario file given, a directory, a FIFO, a
missing parent, /proc, a 300-character name).

Oracle of an accepted run (exit 0), by a hand parse of the written file
(`oem_segments.hand_parse`, CCSDS 502.0-B-3 KVN) and the csv module's reading of the run's
timeline.csv and truth_errors.csv:
- the inputs (the scenario file) unchanged (SHA-256), the JSON summary parses;
- SSB / ICRF / TDB segments; their epochs (astropy's reading of the ISO strings) the run's
  start and then the timeline's epochs (t_sec + t_frac, TDB), to 1 us;
- the states physical (`benchmarks.fuzzing.oem.states_wrong`: bounds, velocities against the
  positions' finite differences, velocity changes against the Sun's gravity);
- the first state the scenario's: position [1, 0, 0] AU and velocity [0, 30, 0] km/s ecliptic
  J2000 rotated to ICRF by the J2000 mean obliquity 84381.448" (a hand rotation), to 1 mm and
  1e-9 m/s;
- each timeline row's truth is its estimate plus its error (timeline r, v + truth_errors err_r,
  err_v; the run's own two outputs, to 14 digits: a consistency check, not a physical one).
A refusal: exit 2, one `error:` line naming --truth-oem or the path.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shutil
import warnings
from pathlib import Path

import numpy as np

from benchmarks.fuzzing import oem as single
from benchmarks.fuzzing.inproc import judge_exit, run_xnav
from benchmarks.fuzzing.oem_segments import J2000, _plain, hand_parse
from benchmarks.fuzzing.outcomes import Tally

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "sim/scenarios/short_consistency.toml"
AU_M = 149_597_870_700.0
OBLIQUITY_RAD = math.radians(84381.448 / 3600.0)
START_R_M = np.array([AU_M, 0.0, 0.0])
START_V_MPS = 30e3 * np.array([0.0, math.cos(OBLIQUITY_RAD), math.sin(OBLIQUITY_RAD)])


def _sha(path) -> str | None:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None


def make_case(rng, work: Path, k: int):
    """(argv, the truth path or None, names a refusal should name, description)."""
    out = work / f"out{k % 3}"
    scn = work / "scenario.toml"
    if not scn.is_file():
        scn.write_text(SCENARIO.read_text())
    days = f"{float(rng.choice([0.3, 0.4, 0.5, 0.6])):g}"
    argv = ["run", str(scn), "--days", days, "--seed", str(int(rng.integers(1, 5))),
            "--out", str(out), "--no-plots", "--quiet", "--json"]
    r = rng.random()
    if r < 0.55:
        op = int(rng.integers(5))
        path = [work / f"truth{k}.oem", work / "existing.oem", Path(os.path.relpath(
            work / "rel.oem")), work / "a name ünï.oem", out / "truth.oem"][op]
        if op == 1:
            path.write_text("an old file, overwritten\n")
        what = ("new", "existing file", "relative", "spaces and non-ASCII", "inside --out")[op]
    else:
        op = int(rng.integers(10))
        fifo = work / "fifo.oem"
        if op == 6 and not fifo.exists():
            os.mkfifo(fifo)
        path = [out / "trajectory.oem", out / "summary.json", out / "plot.png",
                work / "rec.fits", scn, work / "adir", fifo, work / "nodir" / "t.oem",
                Path("/proc/xnav/t.oem"), work / ("x" * 300 + ".oem")][op]
        if op == 5:
            path.mkdir(exist_ok=True)
        if op == 3:
            argv += ["--record", str(path)]
        what = ("on trajectory.oem in --out", "on summary.json in --out", "a PNG in --out",
                "on --record", "on the scenario file", "a directory", "a FIFO",
                "missing parent", "/proc", "300-character name")[op]
    argv += ["--truth-oem", str(path)]
    return argv, path, out, scn, ["--truth-oem", str(path)], f"--truth-oem {what}, days {days}"


def _csv(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {name: [r[i] for r in rows[1:]] for i, name in enumerate(rows[0])}


def truth_wrong(path: Path, out: Path) -> str:
    segs = hand_parse(path.read_text())
    if not all(_plain(m) for m, _, _ in segs):
        return "a segment not SSB / ICRF / TDB"
    t = np.concatenate([(e - J2000).sec for _, e, _ in segs])
    xv = np.vstack([s for _, _, s in segs]) * 1e3
    for k, (_, e, s) in enumerate(segs):
        why = single.states_wrong((e - e[0]).sec, s * 1e3)
        if why:
            return f"segment {k + 1}: {why}"
    keep = np.concatenate([[True], np.diff(t) > 1e-3])      # a boundary epoch written twice
    t, xv = t[keep], xv[keep]
    tl, te = _csv(out / "timeline.csv"), _csv(out / "truth_errors.csv")
    t_tl = np.array([int(a) + float(b) for a, b in zip(tl["t_sec"], tl["t_frac"])])
    if len(t) != len(t_tl) + 1 or np.max(np.abs(t[1:] - t_tl)) > 1e-6 or not t[0] < t_tl[0]:
        return f"{len(t)} epochs, the run's start and {len(t_tl)} timeline epochs expected"
    if np.linalg.norm(xv[0, :3] - START_R_M) > 1e-3 or \
            np.linalg.norm(xv[0, 3:] - START_V_MPS) > 1e-9 * 3e4 + 1e-9:
        return (f"first state {xv[0]} is not the scenario's start "
                f"{np.concatenate([START_R_M, START_V_MPS])}")
    est = np.array([[float(x) for x in tl[f"{q}_{c}_{u}"]] for q, u in (("r", "m"), ("v", "mps"))
                    for c in "xyz"]).T
    err = np.array([[float(x) for x in te[f"err_{q}_{c}_{u}"]] for q, u in (("r", "m"), ("v", "mps"))
                    for c in "xyz"]).T
    truth = est + err
    tol = 2e-13 * np.abs(xv[1:]) + np.array([1e-3] * 3 + [1e-9] * 3)
    if np.any(np.abs(truth - xv[1:]) > tol):
        return "a truth state differs from the timeline's estimate plus its error"
    return ""


def fuzz_truth_oem(n: int, rng, workdir: Path, timeout_s: float = 120.0) -> Tally:
    tally = Tally()
    work = workdir / "truth_oem"
    work.mkdir(exist_ok=True)
    cwd = os.getcwd()
    os.chdir(work)                     # relative paths land in the work folder
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for k in range(n):
                argv, path, out, scn, names, what = make_case(rng, work, k)
                if out.exists():
                    shutil.rmtree(out)
                before = _sha(scn)
                rc, stdout, stderr, exc = run_xnav(argv, timeout_s)
                verdict = judge_exit(rc, stderr, exc, names, timeout_s)
                if verdict is None:
                    try:
                        json.loads(stdout.strip().splitlines()[-1])
                        why = "exit 0 and the scenario file was overwritten" \
                            if _sha(scn) != before else truth_wrong(path, out)
                    except Exception as exc:  # noqa: BLE001
                        why = f"accepted; the oracle cannot read its output: {type(exc).__name__}: {exc}"
                    verdict = ("silently_wrong", why) if why else ("ran_ok", "")
                tally.add(verdict[0], what, verdict[1])
                if _sha(scn) != before:
                    scn.write_text(SCENARIO.read_text())
    finally:
        os.chdir(cwd)
    return tally
