"""Flight-computer resets and the ground's state uplinks in the closed loop.

The host keeps the navigator's checkpoints (`Navigator.last_checkpoint`, built every
`faults.checkpoint_every_days`, rounded to whole cycles). At each `faults.reset_days` the run
stops, the navigator is thrown away, a new one is built from the load document and:

* `reset_checkpoint = "last"`: the last checkpoint is restored and carried to the reset cycle
  (`Navigator.restore(blob, k_now)`); the uplinks sent after the checkpoint was built are sent
  again (the ground replays its command history since the checkpoint's epoch);
* `"corrupted"`: the last checkpoint with one byte of its payload flipped: refused (BAD_CRC),
  then a cold start; `"none"`: a cold start without a checkpoint.

A cold start takes the ground's state uplink at the reset epoch: the truth plus a draw from the
scenario's a priori sigmas (`filter.initial_*`, the knowledge the load document had), the ground's
TDB - tau along the trajectory, and every uplink sent so far again (the timing-model table).
The same state uplink follows a navigation-fault flag (RecordFlag.NAV_FAULT) after
`faults.state_uplink_after_nav_fault_days` (`Navigator.reinitialise`).
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.cycle import run_cycles
from flightnav.cycle_grid import whole_cycles
from flightnav.reset_restore import restart_navigator
from flightnav.status import RecordFlag
from sim.ground.flight_load import initial_sigmas, make_navigator
from sim.ground.spec import GroundSpec
from sim.truth.seeds import stream
from sim.truth.spec import ComputerResets
from sim.truth.world import epoch_record

_NAV_FAULT = int(RecordFlag.NAV_FAULT)      # an int: `int & IntFlag` builds a flag object per cycle


class FaultHost:
    """Wraps the cycle host: stores checkpoints, sends the ground's state after a nav fault."""

    def __init__(self, inner, world, resets: ComputerResets, ground: GroundSpec):
        self.inner = inner
        self.world = world
        self.resets = resets
        self.ground = ground
        self.nav = None
        self.store = None                # (cycle, blob) of the last checkpoint
        self.uplink_at = -1              # cycle after which a state uplink is due
        self.rng = stream(ground.seed, "state_uplink")
        self.events = []                 # (kind, cycle, detail) for the summary
        lag_days = ground.state_uplink_after_nav_fault_days
        self.lag_cycles = whole_cycles(lag_days * DAY_S, ground.cycle_s) if lag_days >= 0 else -1

    @property
    def nav(self):
        return self._nav

    @nav.setter
    def nav(self, nav) -> None:
        self._nav = nav
        if hasattr(self.inner, "nav"):
            self.inner.nav = nav        # a burn host inside follows a restarted navigator

    def begin_cycle(self, k, target, t_start, t_end) -> None:
        self.inner.begin_cycle(k, target, t_start, t_end)

    def end_cycle(self, k, record) -> None:
        self.inner.end_cycle(k, record)
        nav = self.nav
        if nav.last_checkpoint is not None:
            self.store = (nav.k, nav.last_checkpoint)
            nav.last_checkpoint = None
        if int(record["status"]) & _NAV_FAULT:
            self.events.append(("nav_fault", int(k), float(record["t_sec"] + record["t_frac"])))
            if self.lag_cycles >= 0 and self.uplink_at < 0:
                self.uplink_at = k + self.lag_cycles
        if self.uplink_at >= 0 and k >= self.uplink_at:
            x, P, i_s = self.ground_state(nav.k)
            nav.reinitialise(x, P, i_s)
            self.events.append(("state_uplink", int(k), 0.0))
            self.uplink_at = -1

    def ground_state(self, k_now: int):
        """The ground's state at grid cycle k_now: truth + a draw of the a priori sigmas."""
        t = self.nav.grid_epoch(k_now)
        x_true = self.world.truth_states(epoch_record(t))[0]
        sig = initial_sigmas(self.ground.initial)
        x = x_true.copy()
        x[:8] += sig[:8] * self.rng.standard_normal(8)
        x[8] = 1.0
        t_s = np.array([float(t.to_seconds())])
        return x, np.diag(sig ** 2), float(self.world.trajectory.tdb_minus_tau_s(t_s)[0])


def reset_cycles(reset_days, cycle_s: float, n_cycles: int) -> list:
    """The cycles the flight computer resets at (none at the run's first or last cycle)."""
    return sorted({min(n_cycles, whole_cycles(d * DAY_S, cycle_s)) for d in reset_days}
                  - {0, n_cycles})


def checkpoint_every_cycles(ground: GroundSpec) -> int:
    return max(1, whole_cycles(ground.checkpoint_every_days * DAY_S, ground.cycle_s))


def corrupt(blob: bytes) -> bytes:
    """One byte of the payload flipped (the middle one: a float of the covariance, say)."""
    b = bytearray(blob)
    b[len(b) // 2] ^= 0x40
    return bytes(b)


def _restart(host: FaultHost, doc, k_reset: int, uplinks):
    """A new navigator at cycle k_reset: restore the stored checkpoint, else cold start."""
    mode = host.resets.checkpoint
    blob = None
    if mode != "none" and host.store is not None:
        blob = corrupt(host.store[1]) if mode == "corrupted" else host.store[1]

    def build():
        host.nav = make_navigator(doc)      # ground_state reads the grid from host.nav
        return host.nav

    nav, status, _k_ck, resend = restart_navigator(
        build, blob, k_reset, uplinks, host.ground_state, checkpoint_every_cycles(host.ground))
    codes = [int(nav.uplink(item)) for item in resend]
    host.events.append(("reset", int(k_reset), {"restore_status": int(status),
                                                 "uplinks_resent": len(codes),
                                                 "uplinks_refused": sum(c != 0 for c in codes)}))
    return nav


def run_with_faults(nav, doc, n_cycles: int, uplinks, host: FaultHost, source, progress=None):
    """`run_cycles` in segments between resets; returns (records, cpu_us)."""
    nav.checkpoint_every_cycles = checkpoint_every_cycles(host.ground)
    host.nav = nav
    parts, cpus = [], []
    k0 = 0
    for k_end in reset_cycles(host.resets.days, host.ground.cycle_s, n_cycles) + [n_cycles]:
        recs, cpu = run_cycles(host.nav, k_end - k0, uplinks, host, source, progress, k_first=k0)
        parts.append(recs)
        cpus.append(cpu)
        if k_end < n_cycles:
            host.nav = _restart(host, doc, k_end, uplinks)
        k0 = k_end
    return np.concatenate(parts), np.concatenate(cpus)


def fault_summary(host: FaultHost) -> dict:
    """What the run's resets and navigation faults did (summary.json `flight_faults`)."""
    nav = host.nav
    return {"events": [{"kind": kind, "cycle": k, "detail": d} for kind, k, d in host.events],
            "n_restores": int(nav.n_restores), "n_cold_starts": int(nav.n_cold_starts),
            "n_state_uplinks": int(nav.n_state_uplinks),
            "last_restore_status": int(nav.last_restore_status),
            "n_nav_faults": int(nav.nav_monitor.n_faults)}
