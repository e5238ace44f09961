"""Linear covariance analysis against the Monte Carlo of the real closed loop, and its speed.

    python benchmarks/lincov_vs_mc.py --json [--mc-dir benchmarks/lincov_mc] [--no-timing]

For each variant of `benchmarks/lincov_mc_reference.py` whose ensemble file is in `--mc-dir`
(made there once, on seeds 31-60, by that script; this one never runs an ensemble): the
covariance analysis's true position 1-sigma at every cycle of the cruise against the ensemble's
RMS 3-D position error at the same cycle, the fraction of cycles within 15 % and the median
ratio; the same for the filter's own sigma (the analysis's against the mean of the flight
filter's over the runs: does it reproduce the flight's covariance); with TCMs, the B-plane
3-sigma axes right after the last TCM against the ensemble's delivery dispersion (sample
covariance of truth - aim). Timing: one closed-loop run of the default cruise
(`sim.loop.closed_loop.simulate`, seed 1: what `xnav run` does before its files and figures)
and the covariance analysis of the same scenario (inputs, run, summary), in this process, each
twice interleaved after a garbage collection (the better of each), and their ratio; wall
clock, with each side's CPU time beside it (the process's: this machine is shared, and the CPU
ratio moves less with the others' load) and the load average when the timing ended. Warm for
both sides after the first call: the imports, the pulsar catalogue (read once per process, as
one `xnav` command reads it once) and the cruise design's disk cache. Nothing of the
covariance analysis itself is kept between calls (no cache of its own, in memory or on disk):
each timed call builds its inputs, reference, schedule and covariances anew.

The statistical bound that goes with a 30-run RMS: the mean of 30 squared 3-D errors has a
relative standard deviation of about sqrt(2 / (3 * 30)) = 0.15, i.e. 7.5 % on the RMS, so 15 %
is two of its standard deviations at each cycle (and the cycles are correlated over months).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lincov_mc_reference import VARIANTS, variant_scenario  # noqa: E402

TOLERANCE = 0.15


def _lincov(scn):
    from sim.analysis import lincov_products as lp
    from sim.analysis.lincov import run_lincov
    from sim.analysis.lincov_inputs import build_inputs

    res = run_lincov(build_inputs(scn))
    return res, lp.summary(res)


def compare(name: str, mc: dict) -> dict:
    import numpy as np

    from ephemeris.constants import DAY_S
    from sim.analysis.arrival import ellipse_3sigma_km
    from sim.analysis.lincov_products import EARLY_DAYS, pos_sigma_m

    res, summ = _lincov(variant_scenario(name))
    # a run's record of cycle j holds the state at the cycle's end, epoch j + 1 of the analysis
    st, sf = pos_sigma_m(res.P_true)[1:], pos_sigma_m(res.P_filter)[1:]
    rms = np.sqrt(np.array(mc["mean_err2_m2"]))
    fsig = np.sqrt(np.array(mc["mean_filter_var_m2"]))
    k = min(len(st), len(rms))
    st, sf, rms, fsig = st[:k], sf[:k], rms[:k], fsig[:k]
    ratio, fratio = st / rms, sf / fsig
    days = (res.t_s[1:k + 1] - res.inputs.t0_s) / DAY_S
    late = days >= EARLY_DAYS
    out = {"variant": name, "changes": VARIANTS[name][1], "scenario": VARIANTS[name][0],
           "seeds": f"{min(mc['seeds'])}-{max(mc['seeds'])}", "n_runs": len(mc["seeds"]),
           "n_epochs": int(k),
           "fraction_within_15pct": float(np.mean(np.abs(ratio - 1) <= TOLERANCE)),
           "median_ratio_lincov_over_mc": float(np.median(ratio)),
           "fraction_within_15pct_after_day30": float(np.mean(np.abs(ratio[late] - 1)
                                                               <= TOLERANCE)),
           "filter_sigma_fraction_within_15pct": float(np.mean(np.abs(fratio - 1) <= TOLERANCE)),
           "filter_sigma_median_ratio": float(np.median(fratio)),
           "mc_rms_over_mc_filter_sigma_median": float(np.median(rms / fsig)),
           "lincov_true_over_filter_median": float(np.median(st[late] / sf[late])),
           "lincov_pos_sigma_rms_after_day30_km": summ["pos_sigma_true_km_rms_after_day30"],
           "mc_pos_err_rms_km_median": float(np.median(mc["pos_err_rms_km"])),
           "accepted_mc_mean": float(np.mean(mc["accepted"])),
           "accepted_lincov_expected": summ["expected_accepted"]}
    if "delivery_error_km" in mc and "bplane_delivery" in summ:
        d = np.array(mc["delivery_error_km"])
        a, b, ang = ellipse_3sigma_km(np.cov(d.T))
        lt = summ["bplane_delivery"]["true"]
        lf = summ["bplane_delivery"]["filter"]
        pred = [np.array(c) for c in mc.get("predicted_delivery_cov_km2", []) if c is not None]
        pa, pb, _ = ellipse_3sigma_km(np.mean(pred, axis=0)) if pred else (None, None, None)
        out["bplane"] = {
            "mc_dispersion_3sigma_km": [a, b], "mc_angle_deg": ang,
            "mc_filter_predicted_3sigma_km_mean_cov": [pa, pb],
            "lincov_true_3sigma_km": [lt["sigma3_major_km"], lt["sigma3_minor_km"]],
            "lincov_true_angle_deg": lt["angle_deg"],
            "lincov_filter_3sigma_km": [lf["sigma3_major_km"], lf["sigma3_minor_km"]],
            "ratio_major": lt["sigma3_major_km"] / a, "ratio_minor": lt["sigma3_minor_km"] / b,
            "within_15pct": bool(abs(lt["sigma3_major_km"] / a - 1) <= TOLERANCE
                                 and abs(lt["sigma3_minor_km"] / b - 1) <= TOLERANCE)}
    return out


def timing() -> dict:
    from sim.loop.closed_loop import simulate
    from sim.scenario import schema

    scn = schema.load_default()
    _lincov(scn)                       # imports and caches warm on both sides before timing
    t_run, t_cov, c_run, c_cov = [], [], [], []
    for _ in range(2):
        gc.collect()                   # each side starts without the other's garbage
        t, c = time.perf_counter(), time.process_time()
        simulate(scn)
        t_run.append(time.perf_counter() - t)
        c_run.append(time.process_time() - c)
        gc.collect()
        t, c = time.perf_counter(), time.process_time()
        _lincov(scn)
        t_cov.append(time.perf_counter() - t)
        c_cov.append(time.process_time() - c)
    return {"xnav_run_simulate_s": min(t_run), "covariance_s": min(t_cov),
            "speed_ratio": min(t_run) / min(t_cov), "runs_s": t_run, "covariance_runs_s": t_cov,
            "cpu_xnav_run_simulate_s": min(c_run), "cpu_covariance_s": min(c_cov),
            "cpu_speed_ratio": min(c_run) / min(c_cov), "covariance_cached_between_calls": False,
            "load_average_1_5_15_min": list(os.getloadavg())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc-dir", default=str(Path(__file__).resolve().parent / "lincov_mc"))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-timing", action="store_true")
    args = ap.parse_args(argv)
    out = {"variants": []}
    for name in VARIANTS:
        path = Path(args.mc_dir) / f"{name}.json"
        if path.is_file():
            out["variants"].append(compare(name, json.loads(path.read_text())))
        else:
            out["variants"].append({"variant": name, "missing": str(path)})
    if not args.no_timing:
        out["timing"] = timing()
    print(json.dumps(out) if args.json else json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
