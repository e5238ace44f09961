"""Ensemble NEES of a scenario per time bin, split per navigation state, against its interval.

Per seed the closed loop runs once (serially); per cycle after the a-priori epoch the 9-state NEES
and each state's normalised squared error (e_i / sigma_i)^2 (sigma_i from the filter's diagonal;
a consistent filter gives 1 on average for each). Printed per time bin: the ensemble-mean NEES,
the fraction of cycles below / inside / above its 95 % interval for the number of runs
(`sim.analysis.consistency.chi2_interval`, scipy.stats.chi2), and per state the mean (e_i / sigma_i)^2 and the
mean e_i / sigma_i over runs (a bias common to every run shows in the latter).

`--srp-from-prior` draws each run's true SRP scale from the filter's own prior N(1,
initial_srp_scale_sigma) (the truth's `cr`, one draw per seed from its own generator, seeded by
`--srp-seed`) instead of the scenario's fixed `truth.cr`: the ensemble then samples the prior the
filter assumes for that state too.

    python benchmarks/nees_split.py [--json] [--seeds 30] [--first-seed 1] [--days 40]
                                    [--scenario cruise_to_mars] [--bins 0 10 20 32 40]
                                    [--set SECTION.KEY=VALUE] [--srp-from-prior]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.innovation_bias import with_settings  # noqa: E402
from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from sim.analysis.consistency import chi2_interval  # noqa: E402
from sim.loop.closed_loop import simulate  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "clock_bias", "clock_drift", "srp_scale")


def run_seed(scn, seed, truth_cr=None):
    """One run: (days of each cycle after the first, NEES, e / sigma per state)."""
    changes = {"scenario": {"seed": int(seed)}}
    if truth_cr is not None:
        changes["truth"] = {"cr": float(truth_cr)}
    res = simulate(scn.replace(**changes))
    n = int(res.records["n_state"][0])
    sd = np.sqrt(np.diagonal(res.records["P"], axis1=1, axis2=2)[:, :n])
    days = np.arange(len(res.nees)) * scn.filter.cycle_s / DAY_S
    return days[1:], res.nees[1:], (res.errors[:, :n] / sd)[1:]


def srp_truth_crs(scn, n_runs, seed):
    """Per run a true `cr` whose SRP scale (true / onboard nominal) is drawn from N(1, sigma)."""
    f, tr = scn.filter, scn.truth
    nominal_am = f.area_to_mass_m2_kg * f.cr_apriori
    scale = 1.0 + f.initial_srp_scale_sigma * np.random.default_rng(seed).standard_normal(n_runs)
    return scale * nominal_am / tr.area_to_mass_m2_kg


def report(days, nees, ez, edges_day):
    n_runs, n_state = ez.shape[0], ez.shape[2]
    lo, hi = chi2_interval(n_state, n_runs)
    mean = np.nanmean(nees, axis=0)
    out = {"runs": int(n_runs), "n_state": int(n_state), "interval": [round(lo, 3), round(hi, 3)]}
    for a, b in zip(edges_day[:-1], edges_day[1:]):
        sel = (days >= a) & (days < b)
        if not np.any(sel):
            continue
        m = mean[sel]
        out[f"{a:g}-{b:g}"] = {
            "cycles": int(sel.sum()), "nees_mean": round(float(np.mean(m)), 3),
            "below": round(float(np.mean(m < lo)), 3), "above": round(float(np.mean(m > hi)), 3),
            "inside": round(float(np.mean((m >= lo) & (m <= hi))), 3),
            "e2_per_state": dict(zip(STATE_NAMES, np.round(np.mean(ez[:, sel] ** 2, axis=(0, 1)),
                                                           3).tolist())),
            "e_mean_per_state": dict(zip(STATE_NAMES, np.round(np.mean(ez[:, sel], axis=(0, 1)),
                                                               3).tolist()))}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--scenario", default="cruise_to_mars")
    ap.add_argument("--days", type=float, default=40.0)
    ap.add_argument("--bins", type=float, nargs="+", default=[0, 10, 20, 32, 40], metavar="DAY")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--srp-from-prior", action="store_true")
    ap.add_argument("--srp-seed", type=int, default=12345)
    a = ap.parse_args(argv)
    configure_astropy()
    scn = with_settings(scenario.load(a.scenario).replace(scenario={"days": a.days}), a.set)
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    crs = srp_truth_crs(scn, len(seeds), a.srp_seed) if a.srp_from_prior else [None] * len(seeds)
    runs = []
    for seed, cr in zip(seeds, crs):
        runs.append(run_seed(scn, seed, cr))
        print(f"seed {seed} done", file=sys.stderr, flush=True)
    n = min(len(r[0]) for r in runs)
    days = runs[0][0][:n]
    out = report(days, np.array([r[1][:n] for r in runs]), np.array([r[2][:n] for r in runs]),
                 a.bins)
    if a.srp_from_prior:
        out["truth_cr"] = np.round(crs, 4).tolist()
    print(json.dumps(out) if a.json else json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
