"""Five-year soak (`scenarios/soak_5yr.toml`): wall time, memory, covariance, NEES/NIS per window.

Two parts:

1. The whole scenario in closed loop (`sim.loop.closed_loop.simulate`): wall time, peak RSS of the
   process (`resource.getrusage`, kB on Linux), records whose 8/9-state covariance fails a
   Cholesky factorisation (numpy) or carry COV_NOT_PD, and per `--window-days` window the mean
   NEES over the navigation states (expected: their count) and the mean NIS of the dwells that
   formed an innovation (expected 1, gate-rejected ones included).
2. An allocation probe (`tracemalloc`): the same scenario's navigator over `--probe-days`, traced
   after `--warmup-days`. Per cycle: the bytes allocated and freed inside `nav.step` (the traced
   peak above the level before the step: the transient), by kind of cycle (plain, dwell end,
   checkpoint), and the net growth of traced memory over the probe (the whole loop, simulator
   included, and inside the steps alone).

    python benchmarks/soak.py [--json] [--days D] [--window-days W] [--probe-days P]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from flightnav.cycle import run_cycles  # noqa: E402
from flightnav.status import MeasCode, RecordFlag  # noqa: E402
from sim.ground.flight_load import flight_load, make_navigator  # noqa: E402
from sim.ground.uplinks import uplink_schedule  # noqa: E402
from sim.loop import closed_loop  # noqa: E402
from sim.loop.instrument_driver import SimDriver  # noqa: E402
from sim.loop.resets import checkpoint_every_cycles  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402
from sim.scenario.specs import ground_spec, truth_spec
from sim.truth.photons import PhotonSource  # noqa: E402
from sim.truth.world import build_world, record_epochs_s  # noqa: E402


def _windows(res, window_days):
    rec = res.records
    days = (record_epochs_s(rec) - res.world.t0_s) / DAY_S
    has_nis = np.isfinite(rec["meas_nis"]) & (rec["meas_code"] != MeasCode.NONE)
    out = []
    for w0 in np.arange(0.0, days[-1], window_days):
        sel = (days >= w0) & (days < w0 + window_days)
        nis = rec["meas_nis"][sel & has_nis]
        nis_acc = rec["meas_nis"][sel & has_nis & (rec["meas_code"] == MeasCode.ACCEPTED)]
        out.append({"start_day": float(w0), "mean_nees": float(np.mean(res.nees[sel])),
                    "mean_nis": float(np.mean(nis)) if nis.size else None,
                    "n_dwells_with_nis": int(nis.size),
                    # the gate truncates chi2(1) at its 0.997 point: accepted NIS mean 0.971
                    "mean_nis_accepted": float(np.mean(nis_acc)) if nis_acc.size else None,
                    "n_accepted": int(nis_acc.size),
                    "max_nis": float(np.max(nis)) if nis.size else None,
                    "pos_err_rms_km": float(np.sqrt(np.mean(
                        np.sum(res.errors[sel, :3] ** 2, axis=1))) / 1e3)})
    return out


def _not_pd(rec) -> int:
    bad = 0
    for P, n in zip(rec["P"], rec["n_state"]):
        try:
            np.linalg.cholesky(P[:n, :n])
        except np.linalg.LinAlgError:
            bad += 1
    return bad


class _ProbeHost:
    """Cycle host around the closed loop's: traces each `nav.step` after the warm-up."""

    def __init__(self, inner, nav, warmup_cycles):
        self.inner, self.nav, self.warmup = inner, nav, warmup_cycles
        self.rows = []                       # (kind, transient bytes)
        self.start_current = None
        self.step_net = 0                    # traced growth inside the steps (flight side)

    def begin_cycle(self, k, target, t_start, t_end):
        self.inner.begin_cycle(k, target, t_start, t_end)
        if k == self.warmup:
            tracemalloc.start(1)
        if k >= self.warmup:
            self._before = tracemalloc.get_traced_memory()[0]
            if self.start_current is None:
                self.start_current = self._before
            tracemalloc.reset_peak()

    def end_cycle(self, k, record):
        self.inner.end_cycle(k, record)
        if k < self.warmup:
            return
        current, peak = tracemalloc.get_traced_memory()
        self.step_net += current - self._before
        status = int(record["status"])
        kind = ("dwell_end" if status & RecordFlag.DWELL_END
                else "checkpoint" if self.nav.last_checkpoint is not None else "plain")
        self.nav.last_checkpoint = None
        self.rows.append((kind, peak - self._before))


def _probe(scn, warmup_days, probe_days):
    scn = scn.replace(scenario={"days": warmup_days + probe_days})
    truth, ground = truth_spec(scn), ground_spec(scn)
    world = build_world(truth)
    doc = json.loads(json.dumps(flight_load(ground, world)))
    nav = make_navigator(doc)
    nav.checkpoint_every_cycles = checkpoint_every_cycles(ground)
    driver = SimDriver()
    warm = int(warmup_days * DAY_S / scn.filter.cycle_s)
    host = _ProbeHost(closed_loop._InstrumentHost(driver, PhotonSource(truth, world)), nav, warm)
    run_cycles(nav, closed_loop.n_cycles_for(scn), uplink_schedule(ground, world), host, driver)
    end_current = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    by_kind = {}
    for kind, b in host.rows:
        by_kind.setdefault(kind, []).append(b)
    return {"cycles_traced": len(host.rows),
            "transient_bytes_per_cycle": {k: {"median": float(np.median(v)), "max": int(max(v)),
                                              "n": len(v)} for k, v in by_kind.items()},
            "net_traced_growth_bytes": int(end_current - host.start_current),
            "net_growth_inside_nav_step_bytes": int(host.step_net)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--days", type=float, default=None, help="shorter run (default: the scenario's)")
    ap.add_argument("--window-days", type=float, default=100.0)
    ap.add_argument("--warmup-days", type=float, default=5.0)
    ap.add_argument("--probe-days", type=float, default=5.0)
    a = ap.parse_args(argv)
    configure_astropy()
    scn = scenario.load("soak_5yr")
    if a.days is not None:
        scn = scn.replace(scenario={"days": a.days})
    probe = _probe(scn, a.warmup_days, a.probe_days)
    t0 = time.perf_counter()
    res = closed_loop.simulate(scn)
    wall = time.perf_counter() - t0
    rec = res.records
    out = {"scenario": scn.name, "days": scn.days, "cycles": int(len(rec)), "wall_s": wall,
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
           "records_cov_not_pd_cholesky": _not_pd(rec),
           "records_flag_cov_not_pd": int(np.count_nonzero(rec["status"] & RecordFlag.COV_NOT_PD)),
           "health_fault_cycles": int(np.count_nonzero(rec["health"] == 3)),
           "n_accepted": int(rec["n_accepted"][-1]), "n_rejected": int(rec["n_rejected"][-1]),
           "pos_err_rms_km": res.summary.get("pos_err_rms_km"),
           "windows": _windows(res, a.window_days), "allocation_probe": probe,
           "flight_faults": res.summary["flight_faults"]}
    print(json.dumps(out, indent=None if a.json else 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
