"""Flight reset and restore, and an unannounced manoeuvre, on the default cruise (same seed).

Runs (each a whole closed-loop cruise):

* nominal: no fault;
* reset at `--reset-day` restored from the last checkpoint (cadence `--checkpoint-days`);
* the same reset with the checkpoint corrupted (one byte flipped: refused by its CRC, cold
  start from the ground's state uplink);
* an unannounced manoeuvre `--dv` m/s at `--manoeuvre-day` (truth only), with the navigation-fault
  monitor's response and the ground's state uplink `--uplink-lag-days` after the flag.

Figures: position-error RMS (3D, km) from the fault to the end against the nominal run over the
same cycles (ratio), the first flagged navigation fault (day), and the recovery time: the days
from the fault until the 3D error stays below 2x the nominal run's RMS over the same interval.

    python benchmarks/flight_faults.py [--json] [--seed S | --seeds 1,2,3] [--reset-day D]
        [--manoeuvre-day D] [--only reset,corrupted,manoeuvre]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from flightnav.status import RecordFlag  # noqa: E402
from sim.loop import closed_loop  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402
from sim.truth.world import record_epochs_s  # noqa: E402


def _run(scn):
    t0 = time.perf_counter()
    res = closed_loop.simulate(scn)
    days = (record_epochs_s(res.records) - res.world.t0_s) / DAY_S
    err_km = np.linalg.norm(res.errors[:, :3], axis=1) / 1e3
    return res, days, err_km, time.perf_counter() - t0


def _rms(x) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


def _recovery_days(days, err_km, limit_km, t_fault):
    """Days from t_fault until err stays below limit to the end (None if it never does)."""
    after = days >= t_fault
    bad = np.flatnonzero(after & (err_km >= limit_km))
    if bad.size == 0:
        return 0.0
    if bad[-1] == len(days) - 1:
        return None
    return float(days[bad[-1] + 1] - t_fault)


def _first_below(days, err_km, limit_km, t_fault):
    """Days from t_fault to the first record after the error's peak that is below limit."""
    after = np.flatnonzero(days >= t_fault)
    k_peak = after[np.argmax(err_km[after])]
    ok = np.flatnonzero((np.arange(len(days)) > k_peak) & (err_km < limit_km))
    return float(days[ok[0]] - t_fault) if ok.size else None


def _fault_figures(days, err, nominal_err, t_fault, wall_s, res):
    after = days >= t_fault
    nom_rms = _rms(nominal_err[after])
    rms = _rms(err[after])
    nf = np.flatnonzero(res.records["status"] & RecordFlag.NAV_FAULT)
    k40 = after & (days < t_fault + 40.0)
    return {"pos_rms_after_km": rms, "nominal_pos_rms_after_km": nom_rms,
            "ratio_to_nominal": rms / nom_rms, "pos_rms_40d_after_km": _rms(err[k40]),
            "recovery_days_to_2x_nominal": _recovery_days(days, err, 2.0 * nom_rms, t_fault),
            "first_below_2x_nominal_days": _first_below(days, err, 2.0 * nom_rms, t_fault),
            "max_err_after_km": float(err[after].max()),
            "nav_fault_flag_days": [float(days[k]) for k in nf],
            "flight_faults": res.summary["flight_faults"], "wall_s": wall_s}


def _one_seed(a, seed) -> dict:
    base = scenario.load_default().replace(scenario={"seed": seed})
    _, days, nominal, wall = _run(base)
    out = {"scenario": base.name, "seed": seed, "nominal_wall_s": wall,
           "nominal_pos_rms_km": _rms(nominal)}
    only = set(a.only.split(","))
    for name in ("reset", "corrupted"):
        if name not in only:
            continue
        scn = base.replace(faults={"reset_days": [a.reset_day],
                                   "checkpoint_every_days": a.checkpoint_days,
                                   "reset_checkpoint": "last" if name == "reset" else "corrupted"})
        res, d, err, wall = _run(scn)
        out[name] = _fault_figures(d, err, nominal, a.reset_day, wall, res)
    if "manoeuvre" in only:
        dv = np.array([0.6, -0.6, 0.53]) / np.linalg.norm([0.6, -0.6, 0.53]) * a.dv
        scn = base.replace(truth={"manoeuvres": [{"day": a.manoeuvre_day, "dv_mps": dv.tolist()}]},
                           faults={"state_uplink_after_nav_fault_days": a.uplink_lag_days})
        res, d, err, wall = _run(scn)
        out["manoeuvre"] = {"dv_mps": dv.tolist(), "day": a.manoeuvre_day,
                            **_fault_figures(d, err, nominal, a.manoeuvre_day, wall, res)}
    return out


def _pooled(per_seed: list[dict]) -> dict:
    """Ratio of the RMS pooled over seeds (same cycles after the fault) to the nominal's: one
    seed's ratio swings with the photons its faulted run draws, the pooled one less."""
    pooled = {}
    for name in ("reset", "corrupted", "manoeuvre"):
        runs = [r[name] for r in per_seed if name in r]
        if runs:
            ms = np.mean([f["pos_rms_after_km"] ** 2 for f in runs])
            nom = np.mean([f["nominal_pos_rms_after_km"] ** 2 for f in runs])
            pooled[name] = {"pos_rms_after_km": float(np.sqrt(ms)),
                            "nominal_pos_rms_after_km": float(np.sqrt(nom)),
                            "ratio_to_nominal": float(np.sqrt(ms / nom)),
                            "per_seed_ratio": [f["ratio_to_nominal"] for f in runs]}
    return pooled


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seeds", default=None,
                    help="comma-separated seeds: per-seed figures and the RMS pooled over them")
    ap.add_argument("--reset-day", type=float, default=140.0)
    ap.add_argument("--checkpoint-days", type=float, default=1.0)
    ap.add_argument("--manoeuvre-day", type=float, default=100.0)
    ap.add_argument("--dv", type=float, default=10.0)
    ap.add_argument("--uplink-lag-days", type=float, default=1.0)
    ap.add_argument("--only", default="reset,corrupted,manoeuvre")
    a = ap.parse_args(argv)
    configure_astropy()
    if a.seeds is None:
        out = _one_seed(a, a.seed)
    else:
        seeds = [int(s) for s in a.seeds.split(",")]
        per_seed = [_one_seed(a, s) for s in seeds]
        out = {"world": "realistic (the default cruise)", "seeds": seeds,
               "pooled": _pooled(per_seed), "per_seed": per_seed}
    print(json.dumps(out, indent=None if a.json else 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
