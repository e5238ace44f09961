"""The HIL test harness (the ground side): two processes joined by a loopback link.

`run_hil` builds the scenario's world once for itself (the navigator's load document, the
uplinks, and afterwards the truth to score against), then starts

- the fake instrument process (`hil_stub.instrument_process`), which builds the same world from
  the same seed and serves cycle requests, with the fault injector on its output, and
- the FSW host process (`hil_stub.fsw_host`), which runs the navigator from the packet driver,

joined by os.pipe pairs or one TCP connection on 127.0.0.1 (never another interface), and
collects the FSW's nav-solution and link-status telemetry from a third pipe. It returns the
records, the packet statistics of both ends, and the closed loop's nav error summary.

A reset day of the scenario kills the FSW host process; a new one takes over the same link and
resumes from the checkpoint file the dead one kept (`hil_stub.restart_plan`,
`hil_stub.fsw_restart`).
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ephemeris.errors import RunError
from hil_stub import event_packets as ep
from hil_stub import faults
from hil_stub.driver import CollectingReceiver
from hil_stub.fsw_host import EXIT_GROUND_LOST, EXIT_INSTRUMENT_LOST, encode_uplinks
from hil_stub.restart_plan import RestartPlan, close_quietly, merge_link_counts
from sim.analysis.summary import summarise, truth_errors
from sim.ground.flight_load import flight_load
from sim.ground.uplinks import uplink_schedule
from sim.loop.closed_loop import n_cycles_for
from sim.scenario.specs import ground_spec, truth_spec
from sim.truth.world import build_world

REPO_ROOT = Path(__file__).resolve().parents[1]


class HilError(RunError):
    """A HIL process failed (its exit status and the end of its stderr are in the message)."""


@dataclass
class HilResult:
    records: np.ndarray
    link: dict              # FSW driver + host counters at the end (LINK_STATUS_NAMES)
    instrument: dict        # instrument process summary (packets, events, faults injected)
    summary: dict           # sim.analysis.summary.summarise figures
    received_cycles: int
    wall_s: float
    world: object
    status: str = "ok"      # ok | instrument_lost | fsw_lost | ground_lost
    error: str = ""         # one line when status is not ok
    restarts: list = field(default_factory=list)   # flight-host kills and restarts (restart_plan)


def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _spawn(module: str, args: list, pass_fds: tuple, log: Path, append: bool = False):
    fh = open(log, "ab" if append else "wb")
    proc = subprocess.Popen([sys.executable, "-m", module, *args], pass_fds=pass_fds,
                            cwd=str(REPO_ROOT), env=_child_env(), stdin=subprocess.DEVNULL,
                            stdout=fh, stderr=subprocess.STDOUT)
    fh.close()
    return proc


def _last_line(log: Path) -> str:
    lines = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    return lines[-1].strip() if lines else "(no output)"


def _exit_text(rc) -> str:
    if isinstance(rc, int) and rc < 0:
        return f"killed by {signal.Signals(-rc).name}"
    return f"exit status {rc}"


def _process_status(fsw, inst, wd: Path, got: np.ndarray) -> tuple[str, str]:
    """(status, one-line error) from the two processes' exit statuses after a run."""
    for proc, timeout_s in ((fsw, 60.0), (inst, 60.0 if fsw.returncode == 0 else 2.0)):
        try:      # a stopped instrument (SIGSTOP) after a lost-instrument exit: not 60 s more
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    n_done = int(np.argmin(got)) if not got.all() else len(got)
    if fsw.returncode == 0 and inst.returncode == 0:
        return "ok", ""
    if fsw.returncode == EXIT_INSTRUMENT_LOST:
        return "instrument_lost", (f"instrument process {_exit_text(inst.returncode)}; "
                                   f"{_last_line(wd / 'fsw_host.log')}")
    if fsw.returncode not in (0, EXIT_GROUND_LOST):
        return "fsw_lost", (f"FSW host process {_exit_text(fsw.returncode)} after {n_done} "
                            f"cycles; instrument: {_last_line(wd / 'instrument.log')}")
    if fsw.returncode == EXIT_GROUND_LOST:
        return "ground_lost", _last_line(wd / "fsw_host.log")
    return "instrument_lost", (f"instrument process {_exit_text(inst.returncode)} after the "
                               f"run: {_last_line(wd / 'instrument.log')}")


def _check(proc, name: str, log: Path, timeout_s: float) -> None:
    try:
        rc = proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        rc = "killed after timeout"
    if rc != 0:
        tail = log.read_text(errors="replace")[-3000:]
        raise HilError(f"HIL {name} process exited with {rc}; its output ends:\n{tail}")


def run_hil(scn, fault_spec=None, fault_seed: int = 0, link: str = "pipe", pace_s: float = 0.0,
            cycle_timeout_s: float = 10.0, stall_s: float = 0.2,
            per_packet: int = ep.DEFAULT_EVENTS_PER_PACKET, workdir=None,
            progress=None, watchdog_s: float = 5.0, on_cycle=None) -> HilResult:
    """Run `scn` with the instrument and the FSW in two processes; see the module docstring.

    Parameters
    ----------
    scn : sim.scenario.schema.Scenario
    fault_spec : str or faults.FaultSpec or None
        Faults injected on the instrument -> FSW link (`hil_stub.faults`).
    fault_seed : int
    link : "pipe" or "tcp"
    pace_s : float
        Wall seconds the instrument spreads each cycle over (0: as fast as possible).
    cycle_timeout_s, stall_s : float
        FSW host cycle deadline and stall threshold.
    watchdog_s : float
        Silence of the instrument link (no packet, no heartbeat) the FSW host takes for a lost
        instrument.
    on_cycle : callable(n_received, processes) or None
        Called as telemetry arrives with {"instrument": Popen, "fsw": Popen} (fault tests).

    A process fault (instrument killed or stopped, FSW host killed, link closed) does not raise:
    the result has `status` and a one-line `error`, and `records` holds the cycles received
    before the fault.

    The scenario's flight-computer resets (`faults.reset_days`) are kills of the FSW host
    process, each followed by a new host that restores the checkpoint file (or cold-starts) and
    goes on (`hil_stub.restart_plan`); `restarts` says what each restart did.
    """
    if link not in ("pipe", "tcp"):
        raise ValueError(f"run_hil: link {link!r} is not 'pipe' or 'tcp'")
    spec = fault_spec if isinstance(fault_spec, faults.FaultSpec) else faults.parse_spec(fault_spec)
    wall0 = time.perf_counter()
    truth, ground = truth_spec(scn), ground_spec(scn)
    world = build_world(truth)
    doc = json.loads(json.dumps(flight_load(ground, world)))
    uplinks = encode_uplinks(uplink_schedule(ground, world))
    n_cycles = n_cycles_for(scn)
    tmp = tempfile.TemporaryDirectory(prefix="xnav-hil-") if workdir is None else None
    wd = Path(workdir) if workdir is not None else Path(tmp.name)
    wd.mkdir(parents=True, exist_ok=True)
    run_path, load_path = wd / "instrument_run.json", wd / "fsw_load.json"
    run_path.write_text(json.dumps({"scenario": scn.to_dict(), "faults": spec.to_string(),
                                    "fault_seed": int(fault_seed), "per_packet": per_packet,
                                    "pace_s": pace_s}))
    plan = RestartPlan(truth, ground, world, doc, n_cycles, wd)
    load_path.write_text(json.dumps({"doc": doc, "uplinks": uplinks, "n_cycles": n_cycles,
                                     "cycle_timeout_s": cycle_timeout_s, "stall_s": stall_s,
                                     "watchdog_s": watchdog_s, "per_packet": per_packet,
                                     **plan.load_entries()}))
    sum_r, sum_w = os.pipe()
    links = _Links(link, hold=plan.pending)
    inst = _spawn("hil_stub.instrument_process",
                  ["--config", str(run_path), "--summary-fd", str(sum_w), *links.inst_args],
                  (*links.inst_fds, sum_w), wd / "instrument.log")
    os.close(sum_w)
    tel = _Telemetry(n_cycles, plan, progress, on_cycle, watchdog_s,
                     silence_s=FSW_SILENCE_S + 3.0 * cycle_timeout_s + watchdog_s)
    fsw, tm_r = None, None
    try:
        links.instrument_started()
        fsw, tm_r = links.start_fsw(load_path, wd / "fsw_host.log", [], keep=plan.pending)
        while True:
            killed = tel.collect(fsw, inst, tm_r)
            os.close(tm_r)
            tm_r = None
            if not killed:
                break
            fsw.wait()
            doc_path = plan.prepare(tel.first_missing(), tel.first_missing() - 1)
            fsw, tm_r = links.start_fsw(load_path, wd / "fsw_host.log",
                                        ["--restart", str(doc_path)], keep=plan.pending)
        got, records = tel.got, tel.records
        status, error = _process_status(fsw, inst, wd, got)
        if tel.lost_reason:
            status, error = "fsw_lost", tel.lost_reason
        inst_summary = _read_summary(sum_r)
    finally:
        for proc in (fsw, inst):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        for fd in (tm_r, sum_r):
            if fd is not None:
                os.close(fd)
        links.close()
        restarts = plan.finish()
        if tmp is not None:
            tmp.cleanup()
    link_counts = merge_link_counts(tel.per_host_links)
    if status == "ok" and not got.all():
        status, error = "fsw_lost", f"telemetry of {int((~got).sum())} of {n_cycles} cycles missing"
    n_done = n_cycles if got.all() else int(np.argmin(got))
    records = records[:n_done]        # the cycles before the fault, in order
    if n_done == 0:
        return HilResult(records, link_counts, inst_summary, {}, 0,
                         time.perf_counter() - wall0, world, status, error, restarts)
    truth = world.truth_states(records)
    err, nees_k = truth_errors(records, truth)
    wall_s = time.perf_counter() - wall0
    summary = summarise(scn.name, scn.seed, scn.days, records, err, nees_k, world.t0, wall_s,
                        np.zeros(0))
    return HilResult(records, link_counts, inst_summary, summary, n_done, wall_s, world, status,
                     error, restarts)


class _Links:
    """The instrument <-> FSW link ends: os.pipe pairs or one TCP connection on 127.0.0.1.

    With `hold` (a flight-host restart is planned) the harness keeps the FSW's ends open too
    (on TCP it accepts the connection itself), so that the link outlives a killed FSW host and
    its successor takes the same ends over; otherwise the FSW host owns them alone, and a dead
    host is seen by the instrument at once."""

    def __init__(self, link: str, hold: bool):
        self.link, self.hold = link, hold
        if link == "pipe":
            data_r, data_w = os.pipe()
            cmd_r, cmd_w = os.pipe()
            self.inst_args = ["--data-fd", str(data_w), "--cmd-fd", str(cmd_r)]
            self.inst_fds = (data_w, cmd_r)
            self.fsw_args = ["--data-fd", str(data_r), "--cmd-fd", str(cmd_w)]
            self.fsw_fds = (data_r, cmd_w)
            self.host_ends = [data_r, cmd_w]
        else:
            self.lsock = socket.create_server(("127.0.0.1", 0))
            self.inst_args = ["--connect", str(self.lsock.getsockname()[1])]
            self.inst_fds = ()
            self.fsw_args = ["--listen-fd", str(self.lsock.fileno())]
            self.fsw_fds = (self.lsock.fileno(),)
            self.host_ends = [self.lsock]

    def instrument_started(self) -> None:
        if self.link == "pipe":
            close_quietly(self.inst_fds)
            self.inst_fds = ()
            return
        if not self.hold:
            return
        self.lsock.settimeout(60.0)
        try:
            conn, _ = self.lsock.accept()
        except OSError as exc:
            raise HilError(f"HIL: the instrument process did not connect to 127.0.0.1:"
                           f"{self.lsock.getsockname()[1]} ({exc})") from None
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.lsock.close()
        self.host_ends = [conn]
        self.fsw_args, self.fsw_fds = ["--sock-fd", str(conn.fileno())], (conn.fileno(),)

    def start_fsw(self, load_path: Path, log: Path, extra: list, keep: bool):
        """Start an FSW host on the link (`keep`: the harness keeps its ends for a successor)."""
        tm_r, tm_w = os.pipe()
        proc = _spawn("hil_stub.fsw_host", ["--load", str(load_path), "--tm-fd", str(tm_w),
                                            *self.fsw_args, *extra],
                      (*self.fsw_fds, tm_w), log, append=bool(extra))
        os.close(tm_w)
        if not keep:
            self.close()
        return proc, tm_r

    def close(self) -> None:
        close_quietly(self.host_ends)
        self.host_ends = []


# telemetry silence of a running (not stopped) FSW host taken for a hung one, on top of the
# cycle deadlines it may legitimately wait through: its start (imports, the load) takes seconds
FSW_SILENCE_S = 60.0


def process_stopped(pid: int) -> bool:
    """Whether process `pid` is stopped (SIGSTOP, SIGTSTP: state T or t in /proc/PID/stat);
    False where /proc is absent (the silence bound still ends the wait)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[:1] in (["T"], ["t"])


class _Telemetry:
    """The ground's copy of the nav-solution records and each FSW host's last link status.

    The ground watches the flight host as the flight host watches the instrument: a host that
    is stopped (SIGSTOP) for longer than `watchdog_s`, or that sends no telemetry for
    `silence_s`, is killed and reported lost (`lost_reason`); before, a stopped host held the
    harness for ever (it is alive, so its pipe never closes)."""

    def __init__(self, n_cycles: int, plan: RestartPlan, progress, on_cycle,
                 watchdog_s: float = 5.0, silence_s: float = FSW_SILENCE_S):
        self.watchdog_s, self.silence_s = float(watchdog_s), float(silence_s)
        self.lost_reason = ""
        self.records = np.zeros(n_cycles, dtype=ep.NAV_SOLUTION_DTYPE)
        self.got = np.zeros(n_cycles, dtype=bool)
        self.per_host_links: list = []
        self.plan, self.progress, self.on_cycle = plan, progress, on_cycle
        self.t_kill = None          # monotonic time of the last kill, for the next host

    def first_missing(self) -> int:
        return len(self.got) if self.got.all() else int(np.argmin(self.got))

    def collect(self, fsw, inst, tm_r) -> bool:
        """Telemetry of one FSW host to its end; True when the harness killed it (a planned
        flight-host reset: `RestartPlan.kill_due`)."""
        rx = CollectingReceiver(tm_r, ep.telemetry_link_filter())
        link_counts: dict = {}
        killed = False
        t_kill, self.t_kill = self.t_kill, None     # the previous host's kill (this restarts it)
        n = len(self.got)
        last_t, stopped_since = time.monotonic(), None
        while True:
            ready, _, _ = select.select([tm_r], [], [], min(1.0, self.watchdog_s / 4))
            if ready:
                rx.poll()
            now = time.monotonic()
            if rx.packets:
                last_t, stopped_since = now, None
            elif fsw.poll() is None and self._host_lost(fsw, now, last_t, stopped_since):
                break
            elif stopped_since is None and fsw.poll() is None and process_stopped(fsw.pid):
                stopped_since = now
            for apid, pkt in rx.packets:
                if apid == ep.APID_NAV_SOLUTION:
                    rec = ep.decode_nav_solution(pkt)
                    k = int(rec["cycle"])
                    if 0 <= k < n:
                        self.records[k] = rec
                        self.got[k] = True
                        if t_kill is not None:      # this host's first record after a kill
                            self.plan.done[-1]["outage_s"] = time.monotonic() - t_kill
                            t_kill = None
                        if self.progress is not None:
                            self.progress(int(self.got.sum()), n)
                        if self.on_cycle is not None:
                            self.on_cycle(int(self.got.sum()), {"instrument": inst, "fsw": fsw})
                        if not killed and self.plan.kill_due(k):
                            os.kill(fsw.pid, signal.SIGKILL)
                            killed = True
                            self.t_kill = time.monotonic()
                elif apid == ep.APID_LINK_STATUS:
                    link_counts = ep.decode_link_status(pkt)[1]
            rx.packets.clear()
            if rx.counts["eof"]:
                break
            if not ready and fsw.poll() is not None and inst.poll() is not None:
                break
        self.per_host_links.append(link_counts)
        return killed

    def _host_lost(self, fsw, now: float, last_t: float, stopped_since) -> bool:
        """Kill and report a flight host stopped for watchdog_s or silent for silence_s."""
        if stopped_since is not None and now - stopped_since > self.watchdog_s \
                and process_stopped(fsw.pid):
            why = (f"FSW host process stopped (SIGSTOP) for {now - stopped_since:.1f} s "
                   f"(limit {self.watchdog_s:g} s), no telemetry for {now - last_t:.1f} s: killed")
        elif now - last_t > self.silence_s:
            why = (f"FSW host process sent no telemetry for {now - last_t:.1f} s (limit "
                   f"{self.silence_s:g} s): hung, killed")
        else:
            return False
        fsw.kill()
        fsw.wait()
        self.lost_reason = f"{why} after {self.first_missing()} cycles"
        return True


def _read_summary(sum_r) -> dict:
    """The instrument's summary JSON from its pipe ({} when cut off by its end)."""
    chunks = []
    while True:
        b = os.read(sum_r, 65536)
        if not b:
            break
        chunks.append(b)
    if not chunks:
        return {}
    try:
        return json.loads(b"".join(chunks).decode())
    except ValueError:
        return {}
