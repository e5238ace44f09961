"""Linear covariance analysis against the Monte Carlo of the real closed loop, and its speed.

    python benchmarks/lincov_vs_mc.py --json [--mc-dir benchmarks/lincov_mc] [--no-timing]
                                     [--toa-model estimator|fisher]

For each variant of `benchmarks/lincov_mc_reference.py` whose ensemble file is in `--mc-dir`
(made there once, on seeds 31-60, by that script; this one never runs an ensemble): the
covariance analysis's (with the world's ephemeris offsets as consider parameters, as the runs'
world has them: `xnav covariance --ephemeris-errors`) true position 1-sigma at every cycle of the cruise against the ensemble's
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
one `xnav` command reads it once) and the cruise design's disk cache. Of the covariance
analysis only its two simulations at the expected counts are kept between calls, on disk: the
H-test detection probabilities (`$XNAV_CACHE_DIR/lincov_h_test`) and the flight estimator's
errors on faint dwells (`lincov_toa_errors`; the in-process copies are emptied before each
timed call, so that they are read as a user's second command at the same counts reads them);
each timed call builds its inputs, reference, schedule and covariances anew. The first analysis
at new counts simulates them: its CPU time is given as `cpu_covariance_h_test_cold_s`.
`--toa-model estimator`: the analysis with the flight estimator's simulated errors on faint
dwells (`xnav covariance --toa-model estimator`); the default is the Gaussian at the Fisher bound. The timed analysis
is the default command's (no ephemeris offsets); the CPU time with them is given beside it.

Seed sets: `--mc-dir` holds the 30-run ensembles of seeds 31-60 (`<variant>.json`); each
subdirectory `seeds_*/` holds another set of seeds of the same variants (made the same way,
e.g. `--seeds 61-90 --out benchmarks/lincov_mc/seeds_61_90`). Each set is compared on its own
and all sets of a variant pooled (their per-cycle means weighted by their run counts).

What a finite ensemble can show: if the analysis's true covariance P were exact, an N-run RMS
would still scatter about sqrt(tr P) - the sum of N squared 3-D errors is sum_i lambda_i
chi2_N (lambda_i the eigenvalues of P's position block, Gaussian errors, independent runs) - so
even an exact analysis lands within 15 % at a cycle only with a probability below one. For each
set the benchmark states that probability averaged over the cycles
(`expected_fraction_within_15pct_if_exact`: about 0.87 for 30 runs of the default cruise, whose
error is dominated by one axis, 0.7 of the variance; about 0.97 for 60 runs) and the fraction of
cycles whose RMS lies inside the central 95 % of that sampling distribution
(`fraction_inside_sampling_95pct`: 0.95 expected if the analysis is exact). The draws are seeded
(chi-square, `SAMPLING_DRAWS` per cycle), so the figures repeat exactly.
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
SAMPLING_DRAWS = 2000         # chi-square draws per cycle for the sampling distribution
SAMPLING_SEED = 20261222


TOA_MODEL = "fisher"          # `--toa-model`: the analysis's TOA noise (`LincovInputs.toa_model`)


def _lincov(scn, ephemeris_errors: bool = False):
    from sim.analysis import lincov_products as lp
    from sim.analysis.lincov import run_lincov
    from sim.analysis.lincov_inputs import build_inputs

    res = run_lincov(build_inputs(scn, ephemeris_errors=ephemeris_errors, toa_model=TOA_MODEL))
    return res, lp.summary(res)


def sampling_band(P_pos, n_runs: int, rng):
    """For each cycle: the chance that an n_runs RMS of Gaussian errors of covariance P_pos
    (k, 3, 3) is within TOLERANCE of sqrt(tr P_pos) - read as sqrt(tr P) / RMS, as the
    comparison reads it - and the central 95 % interval of RMS / sqrt(tr P)."""
    import numpy as np

    lam = np.clip(np.linalg.eigvalsh(P_pos), 0.0, None)            # (k, 3)
    tr = lam.sum(axis=1)
    p_in = np.empty(len(tr))
    lo, hi = np.empty(len(tr)), np.empty(len(tr))
    for j0 in range(0, len(tr), 500):                               # bounded memory
        j1 = min(j0 + 500, len(tr))
        chi = rng.chisquare(n_runs, size=(j1 - j0, SAMPLING_DRAWS, 3))
        r = np.sqrt(np.einsum("kdi,ki->kd", chi, lam[j0:j1]) / n_runs / tr[j0:j1, None])
        p_in[j0:j1] = np.mean(np.abs(1.0 / r - 1.0) <= TOLERANCE, axis=1)
        lo[j0:j1], hi[j0:j1] = np.quantile(r, [0.025, 0.975], axis=1)
    return p_in, lo, hi


def pooled(sets: list) -> dict:
    """Seed sets of one variant as one ensemble: per-cycle means weighted by the run counts."""
    import numpy as np

    n = np.array([len(m["seeds"]) for m in sets], dtype=float)
    seeds = [s for m in sets for s in m["seeds"]]
    if len(set(seeds)) != len(seeds):
        raise SystemExit("lincov_vs_mc: seed sets overlap: " + ", ".join(
            f"{min(m['seeds'])}-{max(m['seeds'])}" for m in sets))
    k = min(len(m["mean_err2_m2"]) for m in sets)
    out = dict(sets[0])
    for key in ("mean_err2_m2", "mean_filter_var_m2"):
        out[key] = (sum(w * np.asarray(m[key][:k]) for w, m in zip(n, sets)) / n.sum()).tolist()
    out["seeds"] = seeds
    for key in ("pos_err_rms_km", "accepted", "delivery_error_km", "predicted_delivery_cov_km2"):
        if all(key in m for m in sets):
            out[key] = [v for m in sets for v in m[key]]
    return out


def seed_label(seeds) -> str:
    s = sorted(seeds)
    return f"{s[0]}-{s[-1]}" if s == list(range(s[0], s[-1] + 1)) else ",".join(map(str, s))


def compare(name: str, mc: dict, lincov=None) -> dict:
    import numpy as np

    from ephemeris.constants import DAY_S
    from sim.analysis.arrival import ellipse_3sigma_km
    from sim.analysis.lincov_products import EARLY_DAYS, pos_sigma_m

    res, summ = lincov if lincov is not None else _lincov(variant_scenario(name))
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
           "seeds": seed_label(mc["seeds"]), "n_runs": len(mc["seeds"]),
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
    p_in, lo, hi = sampling_band(res.P_true[1:k + 1, :3, :3], len(mc["seeds"]),
                                 np.random.default_rng(SAMPLING_SEED))
    mc_over = rms / np.sqrt(np.trace(res.P_true[1:k + 1, :3, :3], axis1=1, axis2=2))
    out["expected_fraction_within_15pct_if_exact"] = float(np.mean(p_in))
    out["fraction_inside_sampling_95pct"] = float(np.mean((mc_over >= lo) & (mc_over <= hi)))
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


def _cold_h_test_covariance_s(scn) -> float:
    """CPU s of one analysis whose simulations (the H-test detection probabilities and the
    estimator's errors) are not cached anywhere (a user's first analysis at new counts): their
    disk caches moved to fresh subdirectories for this call, the in-process ones emptied."""
    import shutil
    import uuid

    from sim.analysis import lincov_toa
    from sim.analysis import lincov_toa_errors as lte
    from sim.truth import disk_cache

    old, old_e = lincov_toa.H_CACHE_SUBDIR, lte.ERRORS_CACHE_SUBDIR
    tag = uuid.uuid4().hex
    lincov_toa.H_CACHE_SUBDIR = f"lincov_h_test_cold_{tag}"
    lte.ERRORS_CACHE_SUBDIR = f"lincov_toa_errors_cold_{tag}"
    lincov_toa._H_CACHE.clear()
    lte._ERRORS_CACHE.clear()
    try:
        c = time.process_time()
        _lincov(scn)
        return time.process_time() - c
    finally:
        for sub in (lincov_toa.H_CACHE_SUBDIR, lte.ERRORS_CACHE_SUBDIR):
            shutil.rmtree(disk_cache.cache_root() / sub, ignore_errors=True)
        lincov_toa.H_CACHE_SUBDIR, lte.ERRORS_CACHE_SUBDIR = old, old_e
        lincov_toa._H_CACHE.clear()
        lte._ERRORS_CACHE.clear()


def timing() -> dict:
    from sim.analysis import lincov_toa
    from sim.analysis import lincov_toa_errors as lte
    from sim.loop.closed_loop import simulate
    from sim.scenario import schema

    scn = schema.load_default()
    _lincov(scn)                       # imports and caches warm on both sides before timing
    _lincov(scn, ephemeris_errors=True)
    t_run, t_cov, c_run, c_cov, c_eph = [], [], [], [], []
    for _ in range(2):
        gc.collect()                   # each side starts without the other's garbage
        t, c = time.perf_counter(), time.process_time()
        simulate(scn)
        t_run.append(time.perf_counter() - t)
        c_run.append(time.process_time() - c)
        gc.collect()
        lincov_toa._H_CACHE.clear()     # read from disk, as a user's second command reads it
        lte._ERRORS_CACHE.clear()
        t, c = time.perf_counter(), time.process_time()
        _lincov(scn)
        t_cov.append(time.perf_counter() - t)
        c_cov.append(time.process_time() - c)
        gc.collect()
        c = time.process_time()
        _lincov(scn, ephemeris_errors=True)
        c_eph.append(time.process_time() - c)
    cold = _cold_h_test_covariance_s(scn)
    return {"cpu_covariance_h_test_cold_s": cold, "cpu_speed_ratio_h_test_cold": min(c_run) / cold,
            "cpu_covariance_with_ephemeris_errors_s": min(c_eph),
            "cpu_speed_ratio_with_ephemeris_errors": min(c_run) / min(c_eph),
            "xnav_run_simulate_s": min(t_run), "covariance_s": min(t_cov),
            "speed_ratio": min(t_run) / min(t_cov), "runs_s": t_run, "covariance_runs_s": t_cov,
            "cpu_xnav_run_simulate_s": min(c_run), "cpu_covariance_s": min(c_cov),
            "cpu_speed_ratio": min(c_run) / min(c_cov),
            "cached_between_calls": "only the H-test detection probabilities and the "
                                    "estimator's simulated errors, on disk as a second "
                                    "command at the same counts reads them",
            "toa_model": TOA_MODEL,
            "load_average_1_5_15_min": list(os.getloadavg())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc-dir", default=str(Path(__file__).resolve().parent / "lincov_mc"))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--toa-model", choices=("fisher", "estimator"), default="fisher",
                    help="the analysis's TOA noise on faint dwells (fisher: the former model)")
    args = ap.parse_args(argv)
    global TOA_MODEL
    TOA_MODEL = args.toa_model
    out = {"variants": [], "pooled": []}
    root = Path(args.mc_dir)
    for name in VARIANTS:
        paths = [p / f"{name}.json" for p in [root] + sorted(root.glob("seeds_*"))]
        sets = [json.loads(p.read_text()) for p in paths if p.is_file()]
        if not sets:
            out["variants"].append({"variant": name, "missing": str(paths[0])})
            continue
        lc = _lincov(variant_scenario(name), ephemeris_errors=True)   # the runs' world has them
        out["variants"].extend(compare(name, m, lc) for m in sets)
        if len(sets) > 1:
            out["pooled"].append(compare(name, pooled(sets), lc))
    if not args.no_timing:
        out["timing"] = timing()
    print(json.dumps(out) if args.json else json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
