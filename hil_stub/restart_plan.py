"""The ground's side of flight-host restarts in HIL: when to kill, what the new host is told.

The scenario's `[faults]` reset days (`faults.reset_days`, or `xnav hil --kill-fsw-at-day D`)
are, in HIL, SIGKILLs of the flight host process: when the nav-solution record of the cycle
before a reset cycle (`sim.loop.resets.reset_cycles`) reaches the ground, the harness kills the
host. The host may have run a little further before the signal lands; every record that reached
the ground is kept. A new host process is then started at the first cycle without a record,
`k_now`; it restores the checkpoint file the dead host kept (at `faults.checkpoint_every_days`,
`sim.loop.resets.checkpoint_every_cycles`, as in the closed loop) and carries it to `k_now`, or
cold-starts from the ground's state uplink (`sim.loop.resets.FaultHost.ground_state`: the truth
plus a draw of the a priori sigmas). `faults.reset_checkpoint` = "corrupted" flips one byte of
the file before the restart (as the closed loop flips one of its stored blob), "none" removes
it. The instrument process lives on; the new host re-syncs its link (`hil_stub.fsw_restart`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace

from ephemeris.constants import DAY_S
from flightnav.cycle_grid import CycleGrid
from flightnav.load import config_from_doc
from hil_stub import event_packets as ep
from sim.loop.resets import FaultHost, checkpoint_every_cycles, corrupt, reset_cycles

# counters that are not sums over the hosts of a run
_LAST = ("instrument_events_sent", "eof")
_MAX = ("max_wait_us",)


class RestartPlan:
    """Kill cycles, the checkpoint file, the restart documents of one HIL run."""

    def __init__(self, truth, ground, world, doc, n_cycles: int, workdir: Path):
        self.resets, self.ground, self.world, self.doc = truth.resets, ground, world, doc
        self.kill_cycles = reset_cycles(truth.resets.days, ground.cycle_s, n_cycles)
        self.every_cycles = checkpoint_every_cycles(ground)
        self.mode = truth.resets.checkpoint
        self.workdir = Path(workdir)
        self.checkpoint_path = self.workdir / "fsw_checkpoint.bin"
        self.done: list = []               # one dict per restart
        self._ground = None

    @property
    def pending(self) -> bool:
        return len(self.done) < len(self.kill_cycles)

    def kill_due(self, k_recorded: int) -> bool:
        """True when the record of cycle `k_recorded` is the last before the next kill."""
        return self.pending and k_recorded + 1 >= self.kill_cycles[len(self.done)]

    def _ground_state(self, k_now: int):
        """The ground's state uplink at k_now; its random draw is taken back when the restore
        succeeds, so that only cold starts consume the stream (as in the closed loop)."""
        if self._ground is None:
            self._ground = FaultHost(None, self.world, self.resets, self.ground)
            cfg = config_from_doc(self.doc["config"])
            # the navigator's cycle grid is all ground_state reads of it (no navigator built)
            self._ground.nav = SimpleNamespace(grid_epoch=CycleGrid(cfg.t0, cfg.cycle_s).epoch)
        state = self._ground.rng.bit_generator.state
        x, P, i_s = self._ground.ground_state(k_now)
        return {"x": [float(v) for v in x], "P": P.tolist(), "tdb_minus_tau_s": float(i_s)}, state

    def _fault_checkpoint(self) -> bool:
        """Apply `faults.reset_checkpoint` to the file; True when a file was there."""
        path = self.checkpoint_path
        if not path.exists():
            return False
        if self.mode == "corrupted":
            path.write_bytes(corrupt(path.read_bytes()))
        elif self.mode == "none":
            path.unlink()
        return True

    def prepare(self, k_now: int, k_killed_after: int) -> Path:
        """Write the restart document of the next host (started at cycle `k_now`)."""
        i = len(self.done)
        if self.done and self._report(self.done[-1]).get("restore_status") == 0:
            self._ground.rng.bit_generator.state = self.done[-1]["_rng_state"]
        found = self._fault_checkpoint()
        gs, rng_state = self._ground_state(k_now)
        report = self.workdir / f"fsw_restart_{i + 1}.json"
        doc_path = self.workdir / f"fsw_restart_{i + 1}_in.json"
        doc_path.write_text(json.dumps({"k_now": int(k_now), "ground_state": gs,
                                        "report_path": str(report)}))
        self.done.append({"kill_cycle": int(self.kill_cycles[i]),
                          "last_record_before_kill": int(k_killed_after),
                          "k_now": int(k_now), "checkpoint_fault": self.mode,
                          "checkpoint_file_found": found, "_report": report,
                          "_rng_state": rng_state})
        return doc_path

    def finish(self) -> list:
        """The restarts with the new hosts' reports (restore status, uplinks, sync drops)."""
        return [{k: v for k, v in r.items() if not k.startswith("_")} | self._report(r)
                for r in self.done]

    @staticmethod
    def _report(r) -> dict:
        try:
            return json.loads(r["_report"].read_text())
        except (OSError, ValueError):
            return {}               # the new host died before it wrote its report

    def load_entries(self) -> dict:
        """What the load JSON of every host adds: the checkpoint file and cadence."""
        return {"checkpoint_path": str(self.checkpoint_path),
                "checkpoint_every_cycles": int(self.every_cycles)}


def merge_link_counts(per_host: list) -> dict:
    """One link-status view of a run served by several hosts (each host's last report).

    Counts add up over the hosts; `instrument_events_sent` is the instrument's own (cumulative)
    count. After a kill, `events_lost_link` = sent - received - stale also holds the events the
    killed host had taken in after its last report (they died with it).
    """
    per_host = [c for c in per_host if c]
    if len(per_host) <= 1:
        return dict(per_host[0]) if per_host else {}
    out = {}
    for name in ep.LINK_STATUS_NAMES:
        vals = [int(c.get(name, 0)) for c in per_host]
        out[name] = vals[-1] if name in _LAST else max(vals) if name in _MAX else sum(vals)
    out["events_lost_link"] = max(0, out["instrument_events_sent"] - out["events_received"]
                                  - out["events_stale"])
    return out


def resets_as_run(scn, restarts: list):
    """The scenario with its resets at the cycles the HIL hosts really restarted at (a kill
    lands a little after the record that triggers it): the in-process closed loop's twin."""
    if not restarts:
        return scn
    days = [r["k_now"] * scn.filter.cycle_s / DAY_S for r in restarts]
    return scn.replace(faults={"reset_days": days})


def close_quietly(fds) -> None:
    for fd in fds:
        try:
            fd.close() if hasattr(fd, "close") else os.close(fd)
        except OSError:
            pass
