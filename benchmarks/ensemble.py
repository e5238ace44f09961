"""Ensemble throughput per engine: an `xnav ensemble`-like run of N seeds on each engine.

Each engine of `sim.loop.engines.map_members` runs the same closed-loop members (scenario, seeds): the
process pool and dask with one worker and with `--workers` (default: the machine's cores), plus
the serial engine. Per run: wall seconds (dask's include starting its LocalCluster, as
`xnav ensemble --engine dask` would), members/s, and the speed-up against the same engine with one
worker and against the one-worker process pool, all measured in this run. `identical` says
whether every run's members equal the first run's byte for byte (without their own timings).

The parent process runs one short member first, so that the forked process-pool workers start
with the imports done (dask's workers are fresh interpreters and pay them once each).

    python benchmarks/ensemble.py [--json] [--seeds N] [--scenario NAME] [--days D]
                                  [--workers W] [--engines serial,process,dask]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from sim.loop import engines, ensemble  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402

TIMING_KEYS = ("wall_s", "cycle_cpu_us_p99")


def seeded_bytes(results) -> bytes:
    return engines.canonical_bytes([{**r, "summary": {k: v for k, v in r["summary"].items()
                                                      if k not in TIMING_KEYS}} for r in results])


def timed(engine, jobs, workers):
    t0 = time.perf_counter()
    res = engines.map_members(ensemble._ensemble_member, jobs, engine=engine, workers=workers)
    wall_s = time.perf_counter() - t0
    return {"engine": engine, "workers": workers, "wall_s": round(wall_s, 3),
            "members_per_s": round(len(jobs) / wall_s, 4)}, seeded_bytes(res)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seeds", type=int, default=4, help="members (seeds 1..N), default 4")
    ap.add_argument("--scenario", default="short_consistency")
    ap.add_argument("--days", type=float, default=2.0, help="days per member (default 2)")
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--engines", default="serial,process,dask")
    a = ap.parse_args()
    if a.seeds < 1:
        raise SystemExit("--seeds must be >= 1")
    configure_astropy()
    scn = scenario.load(a.scenario).replace(scenario={"days": a.days})
    jobs = engines.ensemble_jobs(scn, range(1, a.seeds + 1))
    # warm the parent with a short member: a quarter day, or one dwell where dwells are longer
    warm_days = min(a.days, max(0.25, 1.01 * scn.schedule.dwell_s / DAY_S))
    ensemble._ensemble_member(engines.ensemble_jobs(scn.replace(scenario={"days": warm_days}),
                                                       [0])[0].payload)
    names = [e for e in a.engines.split(",") if e]
    if "dask" in names and not engines.dask_available():
        names.remove("dask")
    runs, digests = [], []
    for engine in names:
        for w in ([1] if engine == "serial" else sorted({1, a.workers})):
            row, digest = timed(engine, jobs, w)
            runs.append(row)
            digests.append(digest)
    one = {r["engine"]: r["wall_s"] for r in runs if r["workers"] == 1}
    base = one.get("process", runs[0]["wall_s"])
    for r in runs:
        r["speedup_vs_same_engine_1_worker"] = round(one[r["engine"]] / r["wall_s"], 3)
        r["speedup_vs_process_1_worker"] = round(base / r["wall_s"], 3)
    out = {"scenario": scn.name, "days_per_member": a.days, "members": a.seeds,
           "cpu_count": os.cpu_count(), "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
           "identical": all(d == digests[0] for d in digests), "runs": runs}
    print(json.dumps(out, indent=None if a.json else 2))    # --json: one line


if __name__ == "__main__":
    main()
