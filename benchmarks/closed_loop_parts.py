"""Per-part CPU of one default `xnav run`, in a fresh interpreter, with the floor of each part.

Run as a child (`python benchmarks/closed_loop_parts.py OUT_DIR`, in the tree to measure: the
`sim` it imports is the working directory's, so that `closed_loop.py --baseline-commit` can
measure the old tree with this same meter): it wraps the run's parts in
process-CPU meters (`time.process_time`, which only adds a few microseconds per call: the
parts are called at most ~10,000 times), runs `xnav run --quiet --out OUT_DIR`, and prints one
JSON object: the CPU seconds of each part, their sum and the process's total. The flight
software's CPU is the run's own per-cycle meter (`RunResult.cycle_cpu_us`); the photon
generator's, `PhotonSource._generate`; "loop_other" is the cycle loop without those two (the
fault, burn and instrument hosts, the driver, the cycle bookkeeping). Where `xnav run` defers
its CSV and OEM writes to the end of its block (`sim.formats.deferred_writes`) they are metered
there as "products"; where it draws the figures in a forked worker
(`sim.analysis.figure_worker`), the worker's CPU (the children's, `RUSAGE_CHILDREN`) is added to
"figures" and to the total.

`FLOOR_CPU_S` is an estimate, per part, of what numpy-level code could reach on this machine
(one core of the 2-core box the issue measures on), each with its reasoning: not measured,
a target to compare with.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import sys
import time

C_START = time.process_time()
sys.path.insert(0, os.getcwd())

# (floor CPU s, why): the floor counts the arithmetic a part cannot avoid plus numpy's per-call
# overhead (~0.5-1 us a call) at a plausible minimum of calls
FLOOR_CPU_S = {
    "startup_imports": (0.6, "numpy, scipy.special/linalg/integrate (the run needs them), the "
                             "project's own modules; no astropy, no pyplot before the figures"),
    "truth_propagation": (0.6, "17,057 DOP853 right-hand sides at ~25 us (12 Chebyshev "
                               "segments, 11 bodies: ~20 numpy calls) + scipy's step ~0.15 s"),
    "world_other": (0.05, "clock grid, pulsar noise, instrument set-up: a few vector draws"),
    "flight_load": (0.02, "the templates are cached on disk: a read and the load document"),
    "uplinks": (0.02, "a few dozen schedule entries"),
    "flight_software": (2.0, "9,676 cycles x ~120 us (EKF 9x9 predict, propagator, record) + "
                             "452 dwell TOAs x ~1.5 ms (fold, phase prediction, maximisation)"),
    "photons": (0.45, "461 dwells x ~1 ms: ~3e5 photons' draws, arrival-time transfer, "
                      "dead time"),
    "loop_other": (0.15, "9,676 cycles x ~15 us of host and driver bookkeeping"),
    "truth_errors_summary": (0.05, "vectorised truth at 9,676 epochs, NEES, percentiles"),
    "products": (0.35, "timeline.csv, truth_errors.csv and the OEM: ~1e6 numbers formatted "
                       "once by %-formatting (~0.3 us each)"),
    "figures": (1.0, "eight Agg PNGs (matplotlib's draw and PNG encoding, its import), in the "
                     "figure worker (a forked child: its CPU is the children's)"),
}

PARTS = {}


def meter(owner, name: str, part: str) -> None:
    """Add the process CPU of every call of `owner.name` to PARTS[part]."""
    orig = getattr(owner, name)

    def metered(*args, **kwargs):
        c0 = time.process_time()
        try:
            return orig(*args, **kwargs)
        finally:
            PARTS[part] = PARTS.get(part, 0.0) + time.process_time() - c0

    setattr(owner, name, metered)


def main(out_dir: str) -> dict:
    import importlib

    from sim.cli import main as xnav_main

    def first(*names):          # today's module, or its name before the `sim` packages (3fc2f47)
        for name in names:
            try:
                return importlib.import_module(name)
            except ImportError:
                continue
        raise ImportError(names)

    cl = first("sim.loop.closed_loop", "sim.closed_loop")
    world_mod = first("sim.truth.world", "sim.world")
    PhotonSource = first("sim.truth.photons", "sim.photons").PhotonSource
    c_imported = time.process_time()
    cycle_cpu = []
    orig_run_with_faults = cl.run_with_faults

    def run_with_faults(*args, **kwargs):
        records, cpu_us = orig_run_with_faults(*args, **kwargs)
        cycle_cpu.append(cpu_us)
        return records, cpu_us

    cl.run_with_faults = run_with_faults
    meter(cl, "run_with_faults", "loop")
    meter(cl, "build_world", "world")
    meter(world_mod, "_truth_trajectory", "truth_propagation")
    meter(cl, "flight_load", "flight_load")
    meter(cl, "uplink_schedule", "uplinks")
    meter(PhotonSource, "_generate", "photons")
    meter(world_mod.World, "truth_states", "truth_errors_summary")
    for name in ("truth_errors", "summarise", "_add_manoeuvre_summary"):
        meter(cl, name, "truth_errors_summary")
    for name in ("write_flight_products", "write_truth_errors"):
        meter(cl, name, "products")
    meter(cl, "write_figures", "figures")
    meter(cl, "run_scenario", "run_scenario")
    try:        # the CSV files and OEM written when `xnav run`'s deferred block ends (after 3fc2f47)
        deferred = importlib.import_module("sim.formats.deferred_writes")
    except ImportError:
        deferred = None
    if deferred is not None:
        orig_block = deferred.writes_deferred

        @contextlib.contextmanager
        def metered_block():
            with orig_block():
                yield
                c0 = time.process_time()     # the block's end runs the queued writes next
            PARTS["deferred_writes"] = PARTS.get("deferred_writes", 0.0) + (
                time.process_time() - c0)

        deferred.writes_deferred = metered_block
    with contextlib.redirect_stdout(sys.stderr):              # stdout: the JSON only
        status = xnav_main(["run", "--quiet", "--out", out_dir])
    c_end = time.process_time()
    # the figure worker (a forked child, after 3fc2f47), joined before the command returns
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    c_children = children.ru_utime + children.ru_stime
    p = dict(PARTS)
    fsw = float(cycle_cpu[0].sum()) * 1e-6
    parts = {
        "truth_propagation": p["truth_propagation"],
        "world_other": p["world"] - p["truth_propagation"],
        "flight_load": p["flight_load"], "uplinks": p["uplinks"],
        "flight_software": fsw, "photons": p["photons"],
        "loop_other": p["loop"] - fsw - p["photons"],
        "truth_errors_summary": p["truth_errors_summary"],
        "products": p["products"] + p.get("deferred_writes", 0.0),
        "figures": p["figures"] + c_children}
    # start-up: the interpreter's imports, the scenario's load and anything else outside the run
    parts["startup_imports"] = (c_end - C_START) - p["run_scenario"] - p.get("deferred_writes",
                                                                           0.0)
    # (the deferred writes and the worker's CPU are outside run_scenario's own process CPU)
    parts["unattributed_in_run"] = p["run_scenario"] - sum(
        v for k, v in parts.items() if k not in ("startup_imports",)) + (
        p.get("deferred_writes", 0.0) + c_children)
    return {"status": status, "imports_before_main_s": round(c_imported - C_START, 3),
            "cpu_s": {k: round(v, 3) for k, v in parts.items()},
            "floor_cpu_s": {k: v[0] for k, v in FLOOR_CPU_S.items()},
            "floor_reason": {k: v[1] for k, v in FLOOR_CPU_S.items()},
            "total_cpu_s": round(c_end - C_START + c_children, 3),
            "children_cpu_s": round(c_children, 3),
            "floor_total_cpu_s": round(sum(v[0] for v in FLOOR_CPU_S.values()), 2)}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
