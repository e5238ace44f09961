"""Where a navigator cycle allocates: transient bytes per call of the cycle's parts (tracemalloc).

The default cruise runs in closed loop; after `--warmup-days`, every call the navigator's cycle
makes to its parts (state model, EKF time update, event read, dwell tracking, record fill,
scheduler, timing manager, the record copy `step` returns) is wrapped: traced memory before the
call, the traced peak during it, minus the level before = the bytes that call allocated and freed
(its transient), plus what it kept (net). Figures are medians over the traced cycles, by kind of
cycle (plain: no dwell end, no checkpoint; dwell end). The parts are siblings inside `_cycle`,
so resetting the peak at each call does not hide a parent's own allocations; what the cycle
allocates after the last wrapped call (the record copy `step` returns) is reported on its own.

    python benchmarks/cycle_allocations.py [--json] [--warmup-days D] [--probe-days D]
"""

from __future__ import annotations

import argparse
import json
import sys
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from flightnav.cycle import run_cycles  # noqa: E402
from flightnav.status import RecordFlag  # noqa: E402
from sim.ground.flight_load import flight_load, make_navigator  # noqa: E402
from sim.ground.uplinks import uplink_schedule  # noqa: E402
from sim.loop import closed_loop  # noqa: E402
from sim.loop.instrument_driver import SimDriver  # noqa: E402
from sim.loop.resets import checkpoint_every_cycles  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402
from sim.scenario.specs import ground_spec, truth_spec
from sim.truth.photons import PhotonSource  # noqa: E402
from sim.truth.world import build_world  # noqa: E402

# (owner attribute on the navigator or "" for the navigator itself, method, label)
WRAPPED = (("model", "step", "state model step (segment read: state, STM, TDB - tau)"),
           ("ekf", "apply_prediction", "EKF time update (P = Phi P Phi^T + Q, checks)"),
           ("frame", "read_events", "event read into the dwell buffer"),
           ("frame", "track", "dwell frame tracking"),
           ("timing", "advance", "timing-model manager advance"),
           ("schedule", "advance", "scheduler advance"),
           ("", "_fill_record", "record fill"),
           ("", "_checkpoint_if_due", "checkpoint check"),
           ("", "_end_dwell", "dwell end (TOA, update)"))


class _Tracer:
    def __init__(self):
        self.on = False
        self.calls = {}                      # label -> transient bytes this cycle

    def wrap(self, obj, name, label):
        inner = getattr(obj, name)

        def wrapped(*args, **kwargs):
            if not self.on:
                return inner(*args, **kwargs)
            before = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            try:
                return inner(*args, **kwargs)
            finally:
                peak = tracemalloc.get_traced_memory()[1]
                self.calls[label] = self.calls.get(label, 0) + peak - before
                tracemalloc.reset_peak()     # the cycle's own peak is taken around each call

        setattr(obj, name, wrapped)


class _Host:
    """The closed loop's instrument host; traces each cycle's `nav.step` after the warm-up."""

    def __init__(self, inner, nav, tracer, warmup_cycles):
        self.inner, self.nav, self.tracer, self.warmup = inner, nav, tracer, warmup_cycles
        self.rows = []                       # (kind, {label: bytes}, whole-cycle transient)

    def begin_cycle(self, k, target, t_start, t_end):
        self.inner.begin_cycle(k, target, t_start, t_end)
        if k == self.warmup:
            tracemalloc.start(1)
        if k >= self.warmup:
            self.tracer.on, self.tracer.calls = True, {}
            self._before = tracemalloc.get_traced_memory()[0]
            self._peak_seen = 0
            tracemalloc.reset_peak()

    def end_cycle(self, k, record):
        self.inner.end_cycle(k, record)
        if k < self.warmup:
            return
        self.tracer.on = False
        kind = "dwell_end" if int(record["status"]) & RecordFlag.DWELL_END else "plain"
        if self.nav.last_checkpoint is not None:
            kind = "checkpoint"
            self.nav.last_checkpoint = None
        rest = tracemalloc.get_traced_memory()[1] - self._before
        self.rows.append((kind, dict(self.tracer.calls), max(rest, 0)))


def probe(warmup_days: float, probe_days: float) -> dict:
    scn = scenario.load_default().replace(scenario={"days": warmup_days + probe_days})
    truth, ground = truth_spec(scn), ground_spec(scn)
    world = build_world(truth)
    nav = make_navigator(json.loads(json.dumps(flight_load(ground, world))))
    nav.checkpoint_every_cycles = checkpoint_every_cycles(ground)
    tracer = _Tracer()
    for owner, name, label in WRAPPED:
        tracer.wrap(getattr(nav, owner) if owner else nav, name, label)
    driver = SimDriver()
    host = _Host(closed_loop._InstrumentHost(driver, PhotonSource(truth, world)), nav, tracer,
                 int(warmup_days * DAY_S / scn.filter.cycle_s))
    run_cycles(nav, closed_loop.n_cycles_for(scn), uplink_schedule(ground, world), host, driver)
    tracemalloc.stop()
    out = {}
    for kind in ("plain", "dwell_end", "checkpoint"):
        rows = [r for r in host.rows if r[0] == kind]
        if not rows:
            continue
        labels = sorted({lab for _, calls, _ in rows for lab in calls})
        per_call = {lab: float(np.median([calls.get(lab, 0) for _, calls, _ in rows]))
                    for lab in labels}
        out[kind] = {"cycles": len(rows),
                     "transient_bytes_median_by_call": dict(sorted(
                         per_call.items(), key=lambda kv: -kv[1])),
                     "after_last_wrapped_call_bytes_median": float(np.median([r[2] for r in rows]))}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--warmup-days", type=float, default=5.0)
    ap.add_argument("--probe-days", type=float, default=5.0)
    a = ap.parse_args(argv)
    configure_astropy()
    res = {"scenario": "cruise_to_mars", "warmup_days": a.warmup_days,
           "probe_days": a.probe_days, **probe(a.warmup_days, a.probe_days)}
    print(json.dumps(res, indent=None if a.json else 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
