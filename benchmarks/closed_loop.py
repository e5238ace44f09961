"""The main job's cost: the default closed-loop run, against the previous method in the same run.

Runs `sim.loop.closed_loop.simulate` (no figures, as in an ensemble member) of the scenario twice in
this process, after a short warm-up run that pays the imports and the one-off caches:

- `default`: the code as it is;
- `baseline`: the previous method, i.e. the previous (segment-by-segment) photon generator, and,
  with `--per-cycle-propagation`, the navigator's per-cycle propagation
  (`dynamics.propagate_per_dwell = False` in the load document), if the flight software has that
  field; if not, the baseline runs without it and the JSON says it was unavailable.

Per run: wall and CPU seconds of the simulation (process CPU), the flight software's CPU (the sum
of the per-cycle CPU of `nav.step`, `RunResult.cycle_cpu_us`) and its share of the CPU, the photon
generator's CPU, cycle CPU p50 / p99; then the ratios baseline / default, and whether the two runs'
navigation records and seeded summary figures are identical (else the largest change of each
summary figure). `--figures` also times the three run figures of `xnav run`.

`--baseline-commit COMMIT` measures instead the whole default `xnav run` (start-up, imports,
products and figures: what a user waits for) here and at COMMIT, side by side in this one run:
COMMIT is checked out into a temporary `git worktree` outside the repository (removed
afterwards), and each side runs `xnav run --out DIR` as a child process of this interpreter
with its own tree as the working directory, so that its own code is imported (each side's
`sim.__file__` is in the JSON; each child may cache its bytecode, as an installed package does, whatever
the caller's PYTHONDONTWRITEBYTECODE). One untimed run per side first warms the shared caches
(`$XNAV_CACHE_DIR`: PINT tables, cruise design, ...); then `--rounds` timed runs per side,
interleaved (baseline, here, baseline, here, ...). Per side: CPU seconds of the child
(user + sys, `resource.getrusage(RUSAGE_CHILDREN)`) and wall seconds, each run's and the
minimum; the ratios baseline / here of the minima; the load averages (`os.getloadavg`) before
and after. `--parts` adds, per side, the CPU of each part of one more run and, here, the floor
estimated for each part (`benchmarks/closed_loop_parts.py`, a child in the side's tree).

`--parts` alone (no baseline commit): only the per-part CPU and floors of the default run here.

    python benchmarks/closed_loop.py [--json] [--scenario NAME] [--days D] [--seed N]
                                     [--per-cycle-propagation] [--no-baseline] [--figures]
    python benchmarks/closed_loop.py [--json] --baseline-commit COMMIT [--rounds N] [--parts]
    python benchmarks/closed_loop.py [--json] --parts
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
T_START = time.perf_counter()             # startup_and_warmup_s counts the imports below

from ephemeris.offline import configure_astropy  # noqa: E402
from flightnav.config import DynamicsConfig  # noqa: E402
from sim.loop import closed_loop  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402
from sim.truth.photons import PhotonSource  # noqa: E402

TIMING_KEYS = ("wall_s", "cycle_cpu_us_p99")      # the only summary figures that are not seeded
PER_DWELL_FIELD = "propagate_per_dwell"


def per_dwell_field_available() -> bool:
    return PER_DWELL_FIELD in {f.name for f in dataclasses.fields(DynamicsConfig)}


@contextlib.contextmanager
def previous_method(per_cycle_propagation: bool):
    """The baseline's switches, undone on exit; also counts the photon generator's CPU."""
    orig_load = closed_loop.flight_load

    def per_cycle_load(ground, world):
        doc = orig_load(ground, world)
        doc["config"]["dynamics"][PER_DWELL_FIELD] = False
        return doc

    PhotonSource.per_segment_generator = True
    if per_cycle_propagation:
        closed_loop.flight_load = per_cycle_load
    try:
        yield
    finally:
        PhotonSource.per_segment_generator = False
        closed_loop.flight_load = orig_load


@contextlib.contextmanager
def photon_cpu_meter(total: list):
    orig = PhotonSource._generate

    def timed(self, *args, **kwargs):
        c0 = time.process_time()
        try:
            return orig(self, *args, **kwargs)
        finally:
            total[0] += time.process_time() - c0

    PhotonSource._generate = timed
    try:
        yield
    finally:
        PhotonSource._generate = orig


def measure(scn) -> tuple[dict, object]:
    photon_cpu = [0.0]
    with photon_cpu_meter(photon_cpu):
        w0, c0 = time.perf_counter(), time.process_time()
        res = closed_loop.simulate(scn)
        wall_s, cpu_s = time.perf_counter() - w0, time.process_time() - c0
    cyc = res.cycle_cpu_us
    fsw_s = float(cyc.sum()) * 1e-6
    return {"wall_s": round(wall_s, 3), "cpu_s": round(cpu_s, 3),
            "fsw_cpu_s": round(fsw_s, 3), "fsw_cpu_share": round(fsw_s / cpu_s, 3),
            "photon_cpu_s": round(photon_cpu[0], 3),
            "cycle_cpu_us_p50": round(float(np.percentile(cyc, 50)), 1),
            "cycle_cpu_us_p99": round(float(np.percentile(cyc, 99)), 1),
            "cycles": int(len(cyc))}, res


def compare(a, b) -> dict:
    """Identical records and seeded summary figures, or the largest change of each figure."""
    same_records = a.records.tobytes() == b.records.tobytes()
    changes = {}
    for k, v in a.summary.items():
        w = b.summary.get(k)
        if k in TIMING_KEYS or v == w:
            continue
        try:
            changes[k] = float(np.max(np.abs(np.asarray(w, float) - np.asarray(v, float))))
        except (TypeError, ValueError):
            changes[k] = f"{v!r} -> {w!r}"
    return {"records_identical": same_records, "summary_identical": not changes,
            "summary_abs_change": changes}


def time_figures(res) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        closed_loop.write_figures(Path(d), res)
        return round(time.perf_counter() - t0, 3)


REPO = Path(__file__).resolve().parents[1]
# the child: report which `sim` it imported, then the `xnav` entry point (sys.path[0] is the cwd)
CHILD = ("import sys, sim; sys.stderr.write('SIM_FILE=' + sim.__file__ + '\\n'); "
         "from sim.cli import main; sys.exit(main(sys.argv[1:]))")


# the children may write and read bytecode caches, as an installed package does (pip compiles
# on install; an editable tree caches on first import): a caller's PYTHONDONTWRITEBYTECODE would
# make every timed run recompile its ~140 modules from source (~0.35 s of CPU each side). The
# untimed warm-up run per side writes the caches.
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _timed_child(tree: Path, out_dir: Path) -> dict:
    """One `xnav run --out out_dir` in `tree` (the working directory): CPU, wall, sim.__file__."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, "run", "--quiet", "--out", str(out_dir)],
                          cwd=tree, capture_output=True, text=True, env=CHILD_ENV)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"xnav run in {tree} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    sim_file = next((ln.split("=", 1)[1] for ln in proc.stderr.splitlines()
                     if ln.startswith("SIM_FILE=")), None)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"cpu_s": round(cpu, 3), "wall_s": round(wall, 3), "sim_file": sim_file}


PARTS_SCRIPT = Path(__file__).resolve().with_name("closed_loop_parts.py")


def parts_of_run(tree: Path, out_dir: Path) -> dict:
    """The per-part CPU (and floors) of one `xnav run` in `tree` (`closed_loop_parts.py`)."""
    proc = subprocess.run([sys.executable, str(PARTS_SCRIPT), str(out_dir)], cwd=tree,
                          capture_output=True, text=True, env=CHILD_ENV)
    if proc.returncode != 0:
        raise RuntimeError(f"parts run in {tree} failed ({proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _product_bytes(path: Path) -> bytes:
    """A product's bytes but its creation time (the OEM header's CREATION_DATE line)."""
    return b"".join(ln for ln in path.read_bytes().splitlines(keepends=True)
                    if not ln.startswith(b"CREATION_DATE"))


def _git(*args) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


def against_commit(commit: str, rounds: int, parts: bool = False) -> dict:
    """The default `xnav run` here and at `commit`, interleaved (module docstring)."""
    full = _git("rev-parse", "--verify", f"{commit}^{{commit}}")
    tmp = Path(tempfile.mkdtemp(prefix="xnav-baseline-"))
    tree = tmp / "tree"
    _git("worktree", "add", "--detach", str(tree), full)
    sides = {"baseline": tree, "here": REPO}
    out = {"baseline_commit": full, "here_commit": _git("rev-parse", "HEAD"),
           "here_dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
           "python": sys.executable, "cpu_count": os.cpu_count(), "rounds": rounds,
           "bytecode_cached": "PYTHONDONTWRITEBYTECODE" not in CHILD_ENV,
           "load_avg_before": [round(x, 2) for x in os.getloadavg()]}
    try:
        runs = {k: [] for k in sides}
        for name, path in sides.items():                       # untimed: warm the caches
            _timed_child(path, tmp / f"warm-{name}")
        for r in range(rounds):
            for name, path in sides.items():
                res = _timed_child(path, tmp / f"{name}-{r}")
                runs[name].append(res)
        for name, path in sides.items():
            files = {x["sim_file"] for x in runs[name]}
            expected = str((path / "sim" / "__init__.py").resolve())
            out[name] = {"sim_file": sorted(files),
                         "imports_its_own_tree": files == {expected},
                         "cpu_s": [x["cpu_s"] for x in runs[name]],
                         "wall_s": [x["wall_s"] for x in runs[name]],
                         "cpu_s_min": min(x["cpu_s"] for x in runs[name]),
                         "wall_s_min": min(x["wall_s"] for x in runs[name])}
        b, h = out["baseline"], out["here"]
        out["ratio_baseline_over_here"] = {"cpu_s": round(b["cpu_s_min"] / h["cpu_s_min"], 3),
                                           "wall_s": round(b["wall_s_min"] / h["wall_s_min"], 3)}
        same = {}
        for f in ("timeline.csv", "truth_errors.csv", "trajectory.oem"):
            pa, pb = tmp / "baseline-0" / f, tmp / "here-0" / f
            same[f] = pa.is_file() and pb.is_file() and _product_bytes(pa) == _product_bytes(pb)
        out["identical_products"] = same
        if parts:
            for name, path in sides.items():
                out[name]["parts"] = parts_of_run(path, tmp / f"parts-{name}")
            out["parts_cpu_s"] = {k: {"baseline": out["baseline"]["parts"]["cpu_s"].get(k),
                                      "here": v}
                                  for k, v in out["here"]["parts"]["cpu_s"].items()}
    finally:
        out["load_avg_after"] = [round(x, 2) for x in os.getloadavg()]
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                       capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], capture_output=True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--scenario", default=None, help="scenario (default: cruise_to_mars)")
    ap.add_argument("--days", type=float, default=None, help="override [scenario].days")
    ap.add_argument("--seed", type=int, default=None, help="override [scenario].seed")
    ap.add_argument("--per-cycle-propagation", action="store_true",
                    help="the baseline also propagates once per cycle (if the navigator can)")
    ap.add_argument("--no-baseline", action="store_true", help="time the default run only")
    ap.add_argument("--figures", action="store_true", help="also time the run figures")
    ap.add_argument("--baseline-commit", default=None, metavar="COMMIT",
                    help="time the default `xnav run` here and at COMMIT (a temporary worktree)")
    ap.add_argument("--parts", action="store_true",
                    help="the CPU of each part of the run and its floor (a child per side)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="timed runs per side with --baseline-commit (default 2)")
    a = ap.parse_args()
    if a.baseline_commit:
        out = against_commit(a.baseline_commit, max(1, a.rounds), a.parts)
        print(json.dumps(out, indent=None if a.json else 2))
        return
    if a.parts:
        with tempfile.TemporaryDirectory() as d:
            out = parts_of_run(REPO, Path(d) / "run")
        out["load_avg"] = [round(x, 2) for x in os.getloadavg()]
        print(json.dumps(out, indent=None if a.json else 2))
        return
    configure_astropy()
    scn = scenario.load(a.scenario) if a.scenario else scenario.load_default()
    changes = {k: v for k, v in (("days", a.days), ("seed", a.seed)) if v is not None}
    scn = scn.replace(scenario=changes) if changes else scn
    closed_loop.simulate(scn.replace(scenario={"days": 1.0}))        # warm-up: imports, caches
    out = {"scenario": scn.name, "days": scn.days, "seed": scn.seed,
           "cpu_count": os.cpu_count(), "startup_and_warmup_s": 0.0}
    out["startup_and_warmup_s"] = round(time.perf_counter() - T_START, 3)
    out["default"], res = measure(scn)
    if a.figures:
        out["default"]["figures_s"] = time_figures(res)
    if not a.no_baseline:
        available = per_dwell_field_available()
        per_cycle = a.per_cycle_propagation and available
        out["baseline_method"] = ["previous photon generator (per segment)"] + (
            ["per-cycle propagation"] if per_cycle else [])
        if a.per_cycle_propagation and not available:
            out["per_cycle_propagation"] = (f"unavailable: flightnav.config.DynamicsConfig has "
                                            f"no field {PER_DWELL_FIELD}")
        with previous_method(per_cycle):
            out["baseline"], base = measure(scn)
        d, b = out["default"], out["baseline"]
        out["ratio_baseline_over_default"] = {
            k: round(b[k] / d[k], 3) if d[k] else None
            for k in ("wall_s", "cpu_s", "fsw_cpu_s", "photon_cpu_s", "cycle_cpu_us_p50",
                      "cycle_cpu_us_p99")}
        out["same_results"] = compare(res, base)
    out["load_avg_1min_at_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out, indent=None if a.json else 2))    # --json: one line


if __name__ == "__main__":
    main()
