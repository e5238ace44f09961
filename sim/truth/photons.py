"""Photon events of a run, dwell by dwell, from the simulated instrument."""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.config import ScheduleConfig
from sim.truth.instrument import generate_dwell
from sim.truth.seeds import stream
from sim.truth.spec import TruthSpec
from sim.truth.world import World


class PhotonSource:
    """The fake instrument's output: each dwell's events generated once, then handed out cycle
    by cycle (by true TDB), with the spec's instrument faults (gaps, shifted dwells).

    Used by the in-process closed loop and by the HIL instrument process alike, so that with a
    clean link both hand the flight software the same bits.

    `per_segment_generator` (class-wide, default False) selects the previous segment-by-segment
    photon loop of `sim.truth.instrument.generate_dwell`: the same events, slower; it is the baseline
    of `benchmarks/closed_loop.py`.
    """

    per_segment_generator = False

    def __init__(self, spec: TruthSpec, world: World):
        self.world = world
        self.rng = stream(spec.seed, "photons")
        # one flight dwell per generated chunk, on the flight's cycle grid
        n_dwell = ScheduleConfig(dwell_s=spec.dwell_s).dwell_cycles(spec.nav_cycle_s)
        self.chunk_s = n_dwell * spec.nav_cycle_s
        self.target = None
        self.t_start = None
        self.t_rel = np.zeros(0)
        self.events = np.zeros(0, dtype=itf.EVENT_DTYPE)
        self.n_dwells = 0
        ins = spec.instrument
        self.gaps_s = [(a * DAY_S, b * DAY_S) for a, b in ins.gaps_days]
        self.outliers = set(ins.outlier_dwells)
        self.outlier_shift_ns = int(round(ins.outlier_shift_us * 1e3))

    def _generate(self, target: str, t_start: MissionTime) -> None:
        w = self.world
        x = w.xray[target]
        dwell = generate_dwell(self.rng, w.instrument, w.true_geometry[target], w.truths[target],
                               w.trajectory, t_start, self.chunk_s, w.t0, w.clock,
                               x["flux_ph_cm2_s"], x["pulsed_fraction"],
                               extra_background_ph_cm2_s=w.extra_background_ph_cm2_s,
                               per_segment=self.per_segment_generator,
                               sun_position=w.sun_position, extra_transfer_s=w.extra_transfer_s)
        self.target, self.t_start = target, t_start
        self.t_rel = dwell.extra["x_tdb_s"]
        self.events = dwell.events
        if self.n_dwells in self.outliers:
            self.events = self.events.copy()
            self.events["clock_ns"] += self.outlier_shift_ns
        self.n_dwells += 1

    def cycle_events(self, target, t_start: MissionTime, t_end: MissionTime) -> np.ndarray:
        """The events of the cycle t_start..t_end on pulsar `target` (None: not observing)."""
        if target is None:
            self.target = None
            return self.events[:0]
        if (target != self.target or (t_end - self.t_start) > self.chunk_s + 1e-6
                or (t_start - self.t_start) < -1e-6):
            self._generate(target, t_start)
        a = float(t_start - self.t_start)
        b = float(t_end - self.t_start)
        t_rel0 = float(t_start - self.world.t0)
        for g0, g1 in self.gaps_s:
            if t_rel0 < g1 and t_rel0 + (b - a) > g0:
                return self.events[:0]          # instrument off (fault): nothing delivered
        lo, hi = np.searchsorted(self.t_rel, [a, b], side="left")
        return self.events[lo:hi]

