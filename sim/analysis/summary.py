"""Against the truth: state errors, NEES, and the summary.json figures of a run."""

from __future__ import annotations

import numpy as np

from ephemeris.constants import C_MPS, DAY_S
from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.status import MeasCode, names
from sim.analysis.consistency import chi2_interval, nees
from sim.analysis.per_pulsar import format_per_pulsar, nis_verdict, per_pulsar_table
from sim.truth.world import record_epochs_s

POS_RMS_SKIP_DAYS = 30.0        # summary: position RMS after the initial convergence


def truth_errors(records: np.ndarray, truth_states: np.ndarray):
    """Errors truth - estimate (N, 9) and the full-state NEES per record (NaN where undefined).

    NEES uses the `n_state` estimated states (8, or 9 with the SRP scale).
    """
    err = truth_states - records["x"]
    n = int(records["n_state"][0]) if len(records) else 8
    e = nees(err[:, :n], records["P"][:, :n, :n])
    return err, e


def summarise(name: str, seed: int, days: float, records: np.ndarray, err: np.ndarray,
              nees_k: np.ndarray, t0: MissionTime, wall_s: float,
              cycle_cpu_us: np.ndarray, pulsar_names=()) -> dict:
    """The summary.json figures (names and definitions as the issue fixes them) of the run
    `name` (its seed and length in days); `pulsar_names`: the load document's list, which the
    records' `meas_pulsar` indexes (the per-pulsar table's keys)."""
    t_days = (record_epochs_s(records) - (float(t0.sec) + float(t0.frac))) / DAY_S
    pos_err_m = np.linalg.norm(err[:, 0:3], axis=1)
    vel_err_mps = np.linalg.norm(err[:, 3:6], axis=1)
    # after the first 30 days (for runs of less than 45 days: after the first half)
    skip_days = (POS_RMS_SKIP_DAYS if t_days[-1] >= 1.5 * POS_RMS_SKIP_DAYS
                 else 0.5 * float(t_days[-1]))
    late = t_days >= skip_days
    codes = records["meas_code"]
    meas = codes != MeasCode.NONE
    accepted = codes == MeasCode.ACCEPTED
    rejected = {}
    for c in np.unique(codes[meas & ~accepted]):
        rejected[names(MeasCode).get(int(c), f"code_{int(c)}")] = int(np.sum(codes == c))
    nis_acc = records["meas_nis"][accepted]
    n_state = int(records["n_state"][0])
    nees_meas = nees_k[meas & np.isfinite(nees_k)]
    out = {
        "scenario": name,
        "seed": seed,
        "days": days,
        "measurements_accepted": int(accepted.sum()),
        "measurements_rejected": rejected,
        "pos_err_rms_km": float(np.sqrt(np.mean(pos_err_m[late] ** 2)) / 1e3),
        "pos_err_max_km": float(np.max(pos_err_m) / 1e3),
        "vel_err_rms_mps": float(np.sqrt(np.mean(vel_err_mps[late] ** 2))),
        "clock_err_rms_us": float(np.sqrt(np.mean(err[late, itf.IDX_CLOCK_BIAS] ** 2))
                                  / C_MPS * 1e6),
        "nees_mean": float(np.mean(nees_meas)) if nees_meas.size else float("nan"),
        "nees_dof": n_state,
        "nis_mean": float(np.mean(nis_acc)) if nis_acc.size else float("nan"),
        "nis_interval_95": list(chi2_interval(1, int(nis_acc.size))) if nis_acc.size else None,
        "nis_verdict": nis_verdict(float(np.mean(nis_acc)) if nis_acc.size else float("nan"),
                                   chi2_interval(1, int(nis_acc.size)) if nis_acc.size else None),
        "wall_s": float(wall_s),
        # None where the cycles were not timed here (the HIL host times its own process)
        "cycle_cpu_us_p99": float(np.percentile(cycle_cpu_us, 99)) if len(cycle_cpu_us) else None,
        "cycles": int(len(records)),
        "pos_err_rms_after_days": skip_days,
        "per_pulsar": per_pulsar_table(records, pulsar_names),
    }
    out["flags"] = run_flags(out)
    return out


def run_flags(s: dict) -> list[str]:
    """What a reader must not miss: the run's NIS and each pulsar's outside its interval."""
    flags = []
    if s["nis_verdict"] in ("below", "above"):
        flags.append(f"nis_{s['nis_verdict']}_interval")
    for name, row in s.get("per_pulsar", {}).items():
        if row["nis_verdict"] in ("below", "above"):
            flags.append(f"nis_{row['nis_verdict']}_interval:{name}")
    return flags


def _dwell_lines(by_pulsar) -> list:
    """What the per-pulsar table does not say: each pulsar's tracked dwells and false locks
    (accepted and refused counts are the table's)."""
    lines = [f"  {name}: {d['tracked']} of {d['dwells']} dwells tracked"
             + (f", {d['false_locks']} false locks" if "false_locks" in d else "")
             for name, d in (by_pulsar or {}).items() if d["tracked"]]
    return ["prior-aided tracking:", *lines] if lines else []


_NIS_WORDS = {"inside": "inside", "none": "no accepted dwell",
              "below": "BELOW it: innovations smaller than the filter expects (pessimistic)",
              "above": "ABOVE it: innovations larger than the filter expects (optimistic)"}


def format_summary(s: dict, out_dir) -> str:
    rej = ", ".join(f"{k} {v}" for k, v in sorted(s["measurements_rejected"].items())) or "none"
    lo_hi = s.get("nis_interval_95") or [float("nan")] * 2
    p99 = s["cycle_cpu_us_p99"]
    p99_text = "not timed" if p99 is None else f"{p99:.0f} us"
    lines = [
        f"scenario {s['scenario']}  seed {s['seed']}  {s['days']:g} days  "
        f"({s['cycles']} cycles in {s['wall_s']:.1f} s wall, cycle CPU p99 {p99_text})",
        f"world: {(s.get('world') or {}).get('kind', 'unstated')} (what the truth used and still "
        "shares with the flight: summary.json `world`)",
        f"measurements: {s['measurements_accepted']} accepted; rejected/refused: {rej}",
        f"position error: RMS {s['pos_err_rms_km']:.2f} km "
        f"(after day {s['pos_err_rms_after_days']:.4g}),"
        f" max {s['pos_err_max_km']:.2f} km",
        f"velocity error RMS {s['vel_err_rms_mps'] * 1e3:.3f} mm/s;"
        f" clock error RMS {s['clock_err_rms_us']:.3f} us",
        f"NIS mean {s['nis_mean']:.3f} (95% interval {lo_hi[0]:.3f}..{lo_hi[1]:.3f}:"
        f" {_NIS_WORDS[s.get('nis_verdict', 'none')]});"
        f" NEES mean {s['nees_mean']:.2f} for {s['nees_dof']} states",
        f"  (one run's NEES: its mean over the dwells, {s['nees_dof']} expected; the epochs are "
        "correlated, so no interval: `xnav ensemble` tests it over seeds)",
        *_dwell_lines(s.get("dwells_by_pulsar")),
    ]
    if s.get("per_pulsar"):
        lines.append(format_per_pulsar(s["per_pulsar"]))
    lines += [f"WARNING: {f.replace('_', ' ')}" for f in s.get("flags", [])]
    lines.append(f"outputs in {out_dir}")
    return "\n".join(lines)


def json_safe(v):
    """NaN/inf -> null, so summary.json stays strict JSON (e.g. no accepted measurement)."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v

