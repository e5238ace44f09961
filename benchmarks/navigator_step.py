"""Cost of one navigator cycle (`Navigator.step`), the flight software alone.

The real stack: onboard ephemeris, fixed-step propagator with STM, process noise, EKF, timing-model
manager and the real TOA estimator per pulsar. The events are unpulsed (uniform in time), so every
dwell runs the whole TOA chain (barycentring, folding, H-test, likelihood maximisation) and ends
in a refusal (no detection): the cost of a dwell end is that of a real one, the filter simply
coasts. `--events-per-dwell` sets the photon count of a dwell (default 400, about the paper's
instrument on B1937+21 in 5e4 s).

The default propagation (once per dwell-and-slew interval, `dynamics.propagate_per_dwell`) is
measured, then the previous method (one propagation per cycle) on the same inputs in the same
process (`per_cycle`, and the ratio of the mean cycle costs); `--per-cycle-propagation` measures
the previous method alone.

    python benchmarks/navigator_step.py [--json] [--cycles N] [--cycle-s S] [--events-per-dwell M]
                                        [--per-cycle-propagation]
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
from ephemeris.onboard import OnboardEphemeris  # noqa: E402
from ephemeris.pulsars import load_catalogue  # noqa: E402
from ephemeris.timescales import MissionTime  # noqa: E402
from flightnav import interfaces as itf  # noqa: E402
from flightnav.config import (DynamicsConfig, FilterConfig, NavigatorConfig,  # noqa: E402
                              ScheduleConfig)
from flightnav.navigator import Navigator  # noqa: E402
from flightnav.status import MeasCode, RecordFlag, name_of  # noqa: E402

NAMES = ("B1937+21", "B1821-24", "J0437-4715")
T0 = MissionTime(852_076_800, 0.0)


class UniformSource:
    def __init__(self, per_cycle, cycle_s, rng):
        self.per_cycle, self.cycle_s, self.rng = per_cycle, cycle_s, rng
        self.buf = np.zeros(0, dtype=itf.EVENT_DTYPE)
        self.pos = 0

    def queue(self, k, observing):
        n = self.per_cycle if observing else 0
        t = np.sort(self.rng.uniform(k * self.cycle_s, (k + 1) * self.cycle_s, n))
        self.buf = np.zeros(n, dtype=itf.EVENT_DTYPE)
        self.buf["clock_ns"] = np.rint(t * 1e9).astype(np.int64)
        self.pos = 0

    def read_events(self, out):
        n = min(len(out), self.buf.size - self.pos)
        out[:n] = self.buf[self.pos:self.pos + n]
        self.pos += n
        return n


def measure(n_cycles: int, cycle_s: float, events_per_dwell: int, seed: int = 0,
            per_cycle_propagation: bool = False) -> dict:
    eph = OnboardEphemeris.load_default()
    cat = load_catalogue()
    cfg = NavigatorConfig(t0=T0, cycle_s=cycle_s, filter=FilterConfig(estimate_srp_scale=True),
                          dynamics=DynamicsConfig(step_s=cycle_s,
                                                  propagate_per_dwell=not per_cycle_propagation),
                          schedule=ScheduleConfig(pulsars=NAMES, dwell_s=5e4, slew_s=600.0))
    r, v = eph.posvel("earth", float(T0.to_seconds()))
    x0 = np.concatenate([r * 1.01, v * 1.03, [0.0, 0.0, 1.0]])
    P0 = np.diag(np.array([1e4] * 3 + [0.01] * 3 + [300.0, 3e-4, 0.1]) ** 2)
    nav = Navigator(cfg, [cat[n] for n in NAMES], eph, x0, P0)
    for p in NAMES:
        nav.uplink(itf.TimingModelUpload(p, cat[p].timing_model, T0, T0, T0 + 400 * DAY_S))
    per_cycle = max(1, int(round(events_per_dwell / nav.n_dwell)))
    src = UniformSource(per_cycle, cycle_s, np.random.default_rng(seed))
    cost = np.zeros(n_cycles)
    dwell_end = np.zeros(n_cycles, dtype=bool)
    for k in range(n_cycles):
        src.queue(nav.k, nav.target is not None)
        t1 = time.perf_counter()
        rec = nav.step(src)
        cost[k] = time.perf_counter() - t1
        dwell_end[k] = bool(rec["status"] & RecordFlag.DWELL_END)
    us = cost * 1e6
    codes = {}
    for e in nav.log.latest():
        name = name_of(MeasCode(int(e["code"])))
        codes[name] = codes.get(name, 0) + 1
    return {
        "benchmark": "navigator_step",
        "propagation": "per_cycle" if per_cycle_propagation else "per_dwell",
        "cycles": n_cycles,
        "cycle_s": cycle_s,
        "events_per_dwell": per_cycle * nav.n_dwell,
        "step_us_mean": float(us.mean()),
        "step_us_p50": float(np.percentile(us, 50)),
        "step_us_p99": float(np.percentile(us, 99)),
        "step_us_max": float(us.max()),
        "dwell_end_us_mean": float(us[dwell_end].mean()) if dwell_end.any() else None,
        "plain_cycle_us_mean": float(us[~dwell_end].mean()),
        "dwell_ends": int(dwell_end.sum()),
        "cruise_250d_flight_s_estimate": float(us.mean() * 1e-6 * 250 * DAY_S / cycle_s),
        "dwell_outcomes": codes,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cycles", type=int, default=400)
    ap.add_argument("--cycle-s", type=float, default=2500.0)
    ap.add_argument("--events-per-dwell", type=int, default=400)
    ap.add_argument("--per-cycle-propagation", action="store_true",
                    help="measure only the previous method (one propagation per cycle)")
    a = ap.parse_args(argv)
    out = measure(a.cycles, a.cycle_s, a.events_per_dwell,
                  per_cycle_propagation=a.per_cycle_propagation)
    if not a.per_cycle_propagation:
        old = measure(a.cycles, a.cycle_s, a.events_per_dwell, per_cycle_propagation=True)
        out["per_cycle"] = {k: old[k] for k in ("step_us_mean", "step_us_p50", "step_us_p99",
                                                "plain_cycle_us_mean", "dwell_end_us_mean")}
        out["per_cycle_over_per_dwell_step_us_mean"] = old["step_us_mean"] / out["step_us_mean"]
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
