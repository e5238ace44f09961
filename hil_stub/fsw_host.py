"""FSW host process: the navigator run by its executive from the packet driver.

The host is what clocks the flight software on a craft. It runs the one cycle loop
(`flightnav.cycle.run_cycles`) the in-process closed loop runs: uplinks due, `nav.cycle_window()`
and `nav.target`, then - instead of a function call into the simulator - a cycle-request
telecommand to the instrument, a wait (bounded by the cycle
deadline) for the instrument's cycle-end mark while the driver drains the link, and
`nav.step(driver)`. Each cycle it emits a nav-solution telemetry packet and a link-status packet
(the driver's and its own counters).

Waiting: a silence of the link longer than `stall_s` while the cycle is incomplete counts as one
link stall; no mark by `cycle_timeout_s` counts a cycle timeout and the navigator steps with what
arrived (late events then arrive in a later cycle, where the driver drops them as stale). The
flight software never stops on a link fault.

Run as a process: ``python -m hil_stub.fsw_host --load LOAD.json --data-fd R --cmd-fd W
--tm-fd T`` or ``--listen-fd L`` (an accepted TCP connection on 127.0.0.1 carries data and
commands) with ``--tm-fd T``.
"""

from __future__ import annotations

import argparse
import json
import select
import socket
import sys
import time

import numpy as np

from ephemeris.errors import RunError
from ephemeris.offline import configure_astropy
from ephemeris.onboard import OnboardEphemeris
from ephemeris.pulsars import load_catalogue
from flightnav.cycle import run_cycles
from flightnav.load import build_navigator, decode_uplink, encode_uplink
from flightnav.status import UplinkCode
from hil_stub import ccsds
from hil_stub import event_packets as ep
from hil_stub.driver import InstrumentDriver, LinkWriter
from hil_stub.fsw_restart import restart_host, store_checkpoint

EXIT_INSTRUMENT_LOST = 3
EXIT_GROUND_LOST = 4


class InstrumentLost(RunError):
    """The instrument process is gone or stalled (watchdog, end of stream, failed request)."""


class GroundLost(RunError):
    """The telemetry link to the ground (the harness) is gone."""


def encode_uplinks(uplinks: list) -> list:
    """[(cycle, item)] -> JSON-able [[cycle, kind, text]] (the flight uplink codec)."""
    return [[int(c), *encode_uplink(item)] for c, item in uplinks]


def decode_uplinks(rows: list) -> list:
    return [(int(c), decode_uplink(kind, text)) for c, kind, text in rows]


def wait_for_cycle(drv: InstrumentDriver, k: int, timeout_s: float, stall_s: float,
                   watchdog_s: float | None = None) -> bool:
    """Drain the link until cycle k's end mark; False at the deadline `timeout_s` (or EOF).

    With `watchdog_s`, a silence of the link that long, or the end of the stream, raises
    `InstrumentLost` instead (the instrument's heartbeat keeps a live link from being silent).

    Counts in the driver's counters: `link_stalls` (at most one per call: the link was silent for
    longer than `stall_s` while the cycle was incomplete), `cycle_timeouts`, `max_wait_us`.
    """
    for name in ep.HOST_COUNTERS:
        drv.counts.setdefault(name, 0)
    fd = drv.fileno()
    t0 = time.monotonic()
    last_bytes, last_t = drv.counts["bytes_read"], t0
    stalled = False
    ok = True
    while True:
        drv.poll()
        now = time.monotonic()
        if drv.cycle_complete(k):
            break
        if drv.counts["bytes_read"] != last_bytes:
            last_bytes, last_t = drv.counts["bytes_read"], now
        elif not stalled and now - last_t > stall_s:
            stalled = True
            drv.counts["link_stalls"] += 1
        if watchdog_s is not None and (drv.counts["eof"] or now - last_t > watchdog_s):
            drv.counts["cycle_timeouts"] += 1
            raise InstrumentLost("end of the instrument link" if drv.counts["eof"] else
                                 f"watchdog: no packet or heartbeat for {now - last_t:.1f} s "
                                 f"(limit {watchdog_s:g} s)")
        if now - t0 > timeout_s or drv.counts["eof"]:
            drv.counts["cycle_timeouts"] += 1
            ok = False
            break
        select.select([fd], [], [], min(0.05, stall_s / 4))
    drv.counts["max_wait_us"] = max(drv.counts["max_wait_us"],
                                   int((time.monotonic() - t0) * 1e6))
    return ok


class _UplinkAudit:
    """The navigator as `run_cycles` sees it, counting uplinks it refuses (UplinkCode != OK):
    the cycle loop drops `nav.uplink`'s return code, the host must not."""

    def __init__(self, nav, counts: dict, log: list):
        self._nav, self._counts, self.log = nav, counts, log

    def uplink(self, item):
        code = self._nav.uplink(item)
        if code is not None and code != UplinkCode.OK:
            self._counts["uplinks_refused"] += 1
            self.log.append((type(item).__name__, getattr(item, "pulsar", ""), int(code)))
        return code

    def __getattr__(self, name):
        return getattr(self._nav, name)


class FswHost:
    """The executive around the navigator, talking to the instrument over packets.

    Parameters
    ----------
    doc : dict
        The navigator's load document (`flightnav.load`).
    uplinks : list of (cycle, item)
    n_cycles : int
    data_stream : socket, fd or file-like
        Instrument -> FSW link (read by the driver).
    cmd : LinkWriter
        FSW -> instrument link (cycle requests).
    tm : LinkWriter or None
        FSW -> ground telemetry.
    cycle_timeout_s, stall_s : float
        Cycle deadline and the silence counted as a stall.
    per_packet : int
        Largest event packet the instrument sends.
    pulsars, ephemeris : catalogue mapping and onboard ephemeris, or None
        The data products (read from the packaged files when None: the host does the I/O).
    checkpoint_path : str or None
        Where the host keeps the navigator's last checkpoint (`hil_stub.fsw_restart`),
        built every `checkpoint_every_cycles` cycles.
    restart : dict or None
        This host replaces one that died (`hil_stub.fsw_restart`): {"k_now", "ground_state",
        "report_path"}.
    """

    def __init__(self, doc, uplinks, n_cycles, data_stream, cmd, tm=None,
                 cycle_timeout_s: float = 10.0, stall_s: float = 0.2,
                 per_packet: int = ep.DEFAULT_EVENTS_PER_PACKET, pulsars=None, ephemeris=None,
                 watchdog_s: float | None = None, checkpoint_path=None,
                 checkpoint_every_cycles: int = 0, restart=None):
        if pulsars is None:
            pulsars = load_catalogue()
        if ephemeris is None:
            ephemeris = OnboardEphemeris.load_default()
        self.build = lambda: build_navigator(doc, pulsars, ephemeris)
        self.checkpoint_path = checkpoint_path
        self.checkpoint_every_cycles = int(checkpoint_every_cycles)
        self.restart = restart
        self.nav = None if restart is not None else self.build()
        if self.nav is not None:
            self.nav.checkpoint_every_cycles = self.checkpoint_every_cycles
        self.names = list(doc["pulsars"])
        cap = max(1 << 16, 2 * int(doc["config"]["schedule"]["dwell_buffer_events"]))
        self.driver = InstrumentDriver(data_stream, event_capacity=cap,
                                       max_events_per_packet=per_packet)
        self.uplinks = list(uplinks)
        self.n_cycles = int(n_cycles)
        self.cmd = cmd
        self.tm = tm
        self.cycle_timeout_s = float(cycle_timeout_s)
        self.stall_s = float(stall_s)
        self.watchdog_s = watchdog_s
        self.status, self.error, self.cycles_done = "ok", "", 0
        self.writer_tc = ep.PacketWriter(ccsds.TYPE_TC)
        self.writer_tm = ep.PacketWriter(ccsds.TYPE_TM)
        self.driver.counts.update(dict.fromkeys(ep.HOST_COUNTERS, 0))
        self.records = np.zeros(self.n_cycles, dtype=ep.NAV_SOLUTION_DTYPE)

    def wait_for_cycle(self, k: int) -> bool:
        return wait_for_cycle(self.driver, k, self.cycle_timeout_s, self.stall_s,
                              self.watchdog_s)

    # the cycle host of `flightnav.cycle.run_cycles`
    def begin_cycle(self, k: int, target, t_start, t_end) -> None:
        """Request cycle k from the instrument and wait (bounded) for its end mark."""
        index = -1 if target is None else self.names.index(target)
        self.driver.begin_cycle(k)
        try:
            self.cmd.write_all(self.writer_tc.cycle_request(k, index, t_start, t_end))
        except OSError as exc:
            raise InstrumentLost(f"cycle request failed: {exc.strerror or exc}") from None
        self.wait_for_cycle(k)

    def end_cycle(self, k: int, record) -> None:
        self.records[k] = record
        self.cycles_done = k + 1
        # the checkpoint is stored before the record goes down: a record on the ground means
        # its cycle's checkpoint is on file (a kill after it finds that one)
        if self.nav.last_checkpoint is not None:
            if self.checkpoint_path is not None:
                try:
                    store_checkpoint(self.checkpoint_path, self.nav.last_checkpoint)
                except OSError:             # the flight software goes on without it
                    self.driver.counts["checkpoint_write_errors"] += 1
            self.nav.last_checkpoint = None
        if self.tm is not None:
            try:
                self.tm.write_all(self.writer_tm.nav_solution(record)
                                  + self.writer_tm.link_status(k, self.driver.counts))
            except OSError as exc:
                raise GroundLost(f"telemetry write failed: {exc.strerror or exc}") from None

    def run(self, progress=None) -> np.ndarray:
        """Run every cycle; on a process fault, stop with `status` and `error` set."""
        try:
            return self._run(progress)
        except InstrumentLost as exc:
            self.status, self.error = "instrument_lost", str(exc)
        except GroundLost as exc:
            self.status, self.error = "ground_lost", str(exc)
        if self.tm is not None and self.status != "ground_lost":
            try:
                self.tm.write_all(self.writer_tm.link_status(self.cycles_done,
                                                             self.driver.counts))
            except OSError:
                pass
        return self.records[:self.cycles_done]

    def _run(self, progress=None) -> np.ndarray:
        drv = self.driver
        self.uplinks_refused: list = []
        k_first = 0
        if self.restart is not None:
            k_first = restart_host(       # restored or cold-started, the link in sync
                self, lambda nav: _UplinkAudit(nav, drv.counts, self.uplinks_refused),
                InstrumentLost)
        nav = self.nav
        audited = _UplinkAudit(nav, drv.counts, self.uplinks_refused)
        self.cycles_done = k_first
        recs, _ = run_cycles(audited, self.n_cycles - k_first, self.uplinks, self, drv, progress,
                             k_first=k_first)
        self.records[k_first:] = recs
        self.cycles_done = self.n_cycles
        t = nav.cycle_window()[0]
        try:
            self.cmd.write_all(self.writer_tc.cycle_request(self.n_cycles, -1, t, t, stop=True))
        except OSError:
            pass                  # every cycle is done; the instrument left a little early
        # drain what is still on the link (the last mark's spare copy) until the instrument
        # closes it, so that the final link status accounts for every packet sent
        t_end = time.monotonic() + min(self.cycle_timeout_s, 5.0)
        while not drv.counts["eof"] and time.monotonic() < t_end:
            select.select([drv.fileno()], [], [], 0.05)
            drv.poll()
        drv.flush_end_of_stream()
        drv.clear_events()
        drv.settle_losses()
        if self.tm is not None:
            try:
                self.tm.write_all(self.writer_tm.link_status(self.n_cycles, drv.counts))
            except OSError as exc:
                raise GroundLost(f"telemetry write failed: {exc.strerror or exc}") from None
        return self.records


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="HIL flight-software host process")
    p.add_argument("--load", required=True, help="load JSON (navigator document, uplinks)")
    p.add_argument("--data-fd", type=int)
    p.add_argument("--cmd-fd", type=int)
    p.add_argument("--listen-fd", type=int, help="listening TCP socket on 127.0.0.1")
    p.add_argument("--sock-fd", type=int, help="connected TCP socket on 127.0.0.1")
    p.add_argument("--tm-fd", type=int, required=True)
    p.add_argument("--restart", help="restart JSON: this host replaces one that died")
    a = p.parse_args(argv)
    configure_astropy()
    load = json.loads(open(a.load, encoding="utf-8").read())
    restart = None if a.restart is None else json.loads(open(a.restart, encoding="utf-8").read())
    if a.sock_fd is not None:
        conn = socket.socket(fileno=a.sock_fd)
        data, cmd = conn, LinkWriter(conn)
    elif a.listen_fd is not None:
        lsock = socket.socket(fileno=a.listen_fd)
        lsock.settimeout(float(load.get("connect_timeout_s", 60.0)))
        try:
            conn, _ = lsock.accept()
        except OSError as exc:
            print(f"fsw_host: instrument_lost at cycle 0: no TCP connection "
                  f"({exc.strerror or type(exc).__name__})", file=sys.stderr)
            return EXIT_INSTRUMENT_LOST
        lsock.close()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        data, cmd = conn, LinkWriter(conn)
    else:
        data, cmd = a.data_fd, LinkWriter(a.cmd_fd)
    host = FswHost(load["doc"], decode_uplinks(load["uplinks"]), load["n_cycles"], data, cmd,
                   LinkWriter(a.tm_fd), cycle_timeout_s=load.get("cycle_timeout_s", 10.0),
                   stall_s=load.get("stall_s", 0.2),
                   per_packet=load.get("per_packet", ep.DEFAULT_EVENTS_PER_PACKET),
                   watchdog_s=load.get("watchdog_s"), checkpoint_path=load.get("checkpoint_path"),
                   checkpoint_every_cycles=load.get("checkpoint_every_cycles", 0),
                   restart=restart)
    host.run()
    if host.status == "ok":
        return 0
    print(f"fsw_host: {host.status} at cycle {host.cycles_done} of {host.n_cycles}: "
          f"{host.error}", file=sys.stderr)
    return EXIT_INSTRUMENT_LOST if host.status == "instrument_lost" else EXIT_GROUND_LOST


if __name__ == "__main__":
    sys.exit(main())
