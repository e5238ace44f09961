"""Monte Carlo reference for the linear covariance analysis: the real closed loop, photons and all.

    python benchmarks/lincov_mc_reference.py --variant default --seeds 31-60 --out benchmarks/lincov_mc

Runs one variant of the default cruise (`VARIANTS` below) over the given seeds with
`sim.loop.closed_loop.simulate` (the realistic world, the flight software as flown) on a local
process pool, and writes `<out>/<variant>.json`: per cycle the ensemble's mean squared 3-D
position error (the square of the RMS the covariance analysis is compared with), the mean of the
flight filter's own position variance, and, with guidance, each run's B-plane delivery error.
`benchmarks/lincov_vs_mc.py` reads these files; it never runs the ensemble itself.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

# The variants compared: the default cruise and one change each (area, pulsar set, dwell), and
# the TCM scenario for the B-plane.
VARIANTS = {
    "default": ("cruise_to_mars", {}),
    "area_200": ("cruise_to_mars", {"instrument": {"area_cm2": 200.0}}),
    "pulsars_j0218": ("cruise_to_mars",
                      {"schedule": {"pulsars": ["B1937+21", "J0218+4232", "J0437-4715"]}}),
    "dwell_25k": ("cruise_to_mars", {"schedule": {"dwell_s": 2.5e4}}),
    "tcm": ("cruise_to_mars_tcm_idealised", {}),
}


def variant_scenario(name: str):
    from sim.scenario import schema

    base, changes = VARIANTS[name]
    scn = schema.load(base)
    return scn.replace(**changes) if changes else scn


def _member(args):
    """One seed: per-cycle squared position error and filter position variance, arrival."""
    import numpy as np

    from sim.loop.closed_loop import simulate
    from sim.scenario.schema import from_dict

    scn_dict, seed = args
    scn = from_dict(scn_dict).replace(scenario={"seed": int(seed)})
    res = simulate(scn)
    err2 = np.sum(res.errors[:, 0:3] ** 2, axis=1)
    var = np.sum(res.records["sigma"][:, 0:3] ** 2, axis=1)
    out = {"seed": int(seed), "err2_m2": err2.tolist(), "filter_var_m2": var.tolist(),
           "cycle": res.records["cycle"].astype(int).tolist(),
           "pos_err_rms_km": res.summary["pos_err_rms_km"],
           "accepted": res.summary["measurements_accepted"]}
    arr = res.summary.get("arrival")
    if arr is not None:
        out["delivery_error_km"] = list(arr["delivery_error_km"])
        pred = arr.get("predicted_delivery")
        if pred is not None:
            out["predicted_delivery_cov_km2"] = pred["cov_km2"]
    return out


def rounded(values, digits: int = 6) -> list:
    """Floats to `digits` significant digits: the file is a statistic of 30 runs (its own
    sampling error is percent), so the stored digits beyond that are noise and bytes."""
    return [float(f"{v:.{digits - 1}e}") for v in values]


def parse_seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-", 1)
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=sorted(VARIANTS), required=True)
    ap.add_argument("--seeds", default="31-60")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/lincov_mc")
    args = ap.parse_args(argv)

    import numpy as np

    from sim.loop.ensemble import _preload

    scn = variant_scenario(args.variant)
    seeds = parse_seeds(args.seeds)
    _preload()
    t0 = time.perf_counter()
    jobs = [(scn.to_dict(), s) for s in seeds]
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.workers) as pool:
            members = list(pool.map(_member, jobs))
    else:
        members = [_member(j) for j in jobs]
    wall = time.perf_counter() - t0
    err2 = np.array([m["err2_m2"] for m in members])
    var = np.array([m["filter_var_m2"] for m in members])
    out = {"variant": args.variant, "scenario": VARIANTS[args.variant][0],
           "changes": VARIANTS[args.variant][1], "seeds": seeds, "wall_s": wall,
           "cycle_s": float(scn.filter.cycle_s), "cycle": members[0]["cycle"],
           "mean_err2_m2": rounded(err2.mean(axis=0)),
           "mean_filter_var_m2": rounded(var.mean(axis=0)),
           "pos_err_rms_km": [m["pos_err_rms_km"] for m in members],
           "accepted": [m["accepted"] for m in members]}
    if "delivery_error_km" in members[0]:
        out["delivery_error_km"] = [m["delivery_error_km"] for m in members]
        out["predicted_delivery_cov_km2"] = [m.get("predicted_delivery_cov_km2") for m in members]
    path = Path(args.out)
    path.mkdir(parents=True, exist_ok=True)
    (path / f"{args.variant}.json").write_text(json.dumps(out) + "\n")
    print(json.dumps({"variant": args.variant, "n": len(seeds), "wall_s": round(wall, 1),
                      "file": str(path / f"{args.variant}.json")}))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(main())
