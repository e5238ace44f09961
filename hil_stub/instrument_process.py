"""Fake instrument process: the simulator's instrument behind a packet link.

It builds the simulated world of a scenario (`sim.truth.world.build_world`: truth trajectory,
true clock, pulsars, instrument) and then serves cycle requests from the FSW: for each
`APID_CYCLE_REQUEST` telecommand (cycle k, target pulsar, window) it takes the events the sim's
fake instrument produces for that window (`sim.truth.photons.PhotonSource`, the very source the
in-process closed loop uses,
so with a clean link the FSW receives the same bits), frames them as event packets followed by a
cycle-end mark (sent `cycle_end_copies` times: the mark is what the host waits for, and one lost
copy should not cost a cycle deadline), passes every packet through the seeded fault injector
and writes it to the link: as fast as possible, or paced over `pace_s` wall seconds per cycle.

Run as a process: ``python -m hil_stub.instrument_process --config RUN.json --data-fd W
--cmd-fd R`` (pipes) or ``--connect PORT`` (a TCP connection to 127.0.0.1 carrying both).
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import sys
import threading
import time

import numpy as np

from ephemeris.offline import configure_astropy
from ephemeris.timescales import MissionTime
from hil_stub import ccsds, faults
from hil_stub import event_packets as ep
from hil_stub.ccsds import TYPE_TM
from hil_stub.driver import CollectingReceiver, LinkWriter
from sim.scenario import schema as scenario_mod
from sim.scenario.specs import truth_spec
from sim.truth.photons import PhotonSource
from sim.truth.world import build_world


class InstrumentServer:
    """Serves cycle requests with the sim's fake instrument.

    Parameters
    ----------
    scn : sim.scenario.schema.Scenario
    out : object with write_all(bytes)
        The instrument -> FSW link (blocking writes).
    injector : faults.FaultInjector or None
    per_packet : int
        Events per event packet.
    pace_s : float
        Wall seconds to spread one cycle's packets over (0: as fast as possible).
    cycle_end_copies : int
    """

    def __init__(self, scn, out, injector=None, per_packet: int = ep.DEFAULT_EVENTS_PER_PACKET,
                 pace_s: float = 0.0, cycle_end_copies: int = 2):
        self.scn = scn
        truth = truth_spec(scn)
        self.world = build_world(truth)
        self.photons = PhotonSource(truth, self.world)
        self.names = list(scn.schedule.pulsars)
        self.out = out
        self.injector = injector
        self.per_packet = int(per_packet)
        self.pace_s = float(pace_s)
        self.cycle_end_copies = int(cycle_end_copies)
        self.writer = ep.PacketWriter(TYPE_TM)
        self.dwell_id = 0
        self._last_target = -1
        self.cycles_served = 0
        self.events_sent = 0
        self.packets_sent = 0
        self.heartbeats_sent = 0
        # one whole packet (all its injected chunks and stalls) at a time on the link: the
        # heartbeat thread never splits a packet
        self.lock = threading.Lock()
        self._hb_writer = ep.PacketWriter(TYPE_TM)
        self._hb_stop = threading.Event()
        self._hb_thread = None

    def start_heartbeat(self, period_s: float = ep.HEARTBEAT_S) -> None:
        """Send a heartbeat every `period_s` from a thread (also while idle between requests)."""
        def beat():
            while not self._hb_stop.wait(period_s):
                try:
                    with self.lock:
                        self.out.write_all(self._hb_writer.heartbeat(
                            self.cycles_served, self.events_sent, self.packets_sent))
                        self.heartbeats_sent += 1
                        self.packets_sent += 1      # heartbeats count as packets sent
                except OSError:
                    return          # the link is gone: the main loop reports it
        self._hb_thread = threading.Thread(target=beat, name="heartbeat", daemon=True)
        self._hb_thread.start()

    def stop_heartbeat(self) -> None:
        self._hb_stop.set()
        if self._hb_thread is not None:
            self._hb_thread.join(timeout=5.0)

    def _send(self, packet: bytes) -> None:
        with self.lock:
            chunks = [packet] if self.injector is None else self.injector.apply(packet)
            for chunk in chunks:
                self.out.write_all(chunk)
            self.packets_sent += 1

    def serve_cycle(self, cycle: int, target: int, t_start: MissionTime, t_end: MissionTime):
        name = self.names[target] if 0 <= target < len(self.names) else None
        if target != self._last_target:
            self.dwell_id += 1
            self._last_target = target
        events = self.photons.cycle_events(name, t_start, t_end)
        pkts = self.writer.event_packets(cycle, self.dwell_id, events, self.per_packet) if len(
            events) else []
        n_ev = len(pkts)
        pkts += [self.writer.cycle_end(cycle, n_ev, len(events), target)
                 for _ in range(self.cycle_end_copies)]
        gap = self.pace_s / len(pkts) if self.pace_s > 0 else 0.0
        for p in pkts:
            if gap:
                time.sleep(gap)
            self._send(p)
        self.cycles_served += 1
        self.events_sent += len(events)

    def handle_request(self, packet: bytes) -> bool:
        """Serve one cycle request; False when it says stop."""
        cycle, target, (s0, f0), (s1, f1), stop = ep.decode_cycle_request(packet)
        if stop:
            return False
        if target == ep.SYNC_TARGET:     # a restarted flight host: mark the end of the old output
            self._send(self.writer.cycle_end(cycle, 0, 0, ep.SYNC_TARGET))
            return True
        self.serve_cycle(cycle, target, MissionTime(np.int64(s0), f0),
                         MissionTime(np.int64(s1), f1))
        return True

    def summary(self) -> dict:
        out = {"cycles_served": self.cycles_served, "events_sent": self.events_sent,
               "packets_sent": self.packets_sent, "heartbeats_sent": self.heartbeats_sent}
        if self.injector is not None:
            out.update(self.injector.summary())
        return out


class CommandReceiver(CollectingReceiver):
    """The instrument's command link: a sequence count that starts again at 0 out of order is
    a restarted flight host (its new packet writer), counted in `sender_restarts`, not a
    packet out of sequence."""

    def __init__(self, stream, ring_bytes: int = 1 << 16):
        super().__init__(stream, ep.command_link_filter(), ring_bytes=ring_bytes)
        self.counts["sender_restarts"] = 0

    def _sequence_ok(self, apid: int, seq: int) -> bool:
        last = self._last_seq[apid]
        if seq == 0 and last >= 0 and last != ccsds.SEQ_COUNT_MOD - 1:
            self._last_seq[apid] = 0
            self.counts["sender_restarts"] += 1
            return True
        return super()._sequence_ok(apid, seq)


def serve(server: InstrumentServer, cmd_stream, idle_timeout_s: float = 120.0) -> dict:
    """Read cycle requests from `cmd_stream` until stop, end of stream or `idle_timeout_s`."""
    rx = CommandReceiver(cmd_stream)
    fd = rx.fileno()
    running, status = True, "ok"
    server.start_heartbeat()
    try:
        while running:
            ready, _, _ = select.select([fd], [], [], idle_timeout_s)
            if not ready:
                status = f"idle for {idle_timeout_s} s: no cycle request"
                break
            rx.poll()
            while rx.packets and running:
                _apid, pkt = rx.packets.pop(0)
                running = server.handle_request(pkt)
            if rx.counts["eof"] and running:
                status = "flight host link closed before the stop request"
                break
    except OSError as exc:       # BrokenPipeError, ConnectionResetError: the FSW host is gone
        status = f"flight host link lost: {exc.strerror or type(exc).__name__}"
    finally:
        server.stop_heartbeat()
    if status == "ok":
        try:      # a last heartbeat: the FSW's loss accounting uses the final events_sent
            with server.lock:
                server.out.write_all(server._hb_writer.heartbeat(
                    server.cycles_served, server.events_sent, server.packets_sent + 1))
                server.heartbeats_sent += 1
                server.packets_sent += 1
        except OSError:
            pass
    out = server.summary()
    out["status"] = status
    out["command_link"] = rx.counters()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="HIL fake instrument process")
    p.add_argument("--config", required=True, help="run description JSON (scenario, faults)")
    p.add_argument("--data-fd", type=int, help="pipe fd to write packets to")
    p.add_argument("--cmd-fd", type=int, help="pipe fd to read cycle requests from")
    p.add_argument("--connect", type=int, help="TCP port on 127.0.0.1 (instead of pipes)")
    p.add_argument("--summary-fd", type=int, help="write the summary JSON here at the end")
    a = p.parse_args(argv)
    configure_astropy()
    run = json.loads(open(a.config, encoding="utf-8").read())
    scn = scenario_mod.from_dict(run["scenario"], source=a.config)
    spec = faults.parse_spec(run.get("faults"))
    injector = (faults.FaultInjector(spec, np.random.default_rng(int(run.get("fault_seed", 0))))
                if spec.any else None)
    if a.connect is not None:
        sock = socket.create_connection(("127.0.0.1", a.connect))
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        out, cmd = LinkWriter(sock), sock
    else:
        out, cmd = LinkWriter(a.data_fd), a.cmd_fd
    server = InstrumentServer(scn, out, injector, per_packet=int(run.get("per_packet", 256)),
                              pace_s=float(run.get("pace_s", 0.0)),
                              cycle_end_copies=int(run.get("cycle_end_copies", 2)))
    summary = serve(server, cmd, float(run.get("idle_timeout_s", 120.0)))
    if summary["status"] != "ok":
        print(f"instrument: {summary['status']} after {summary['cycles_served']} cycles",
              file=sys.stderr)
    if a.summary_fd is not None:
        try:
            LinkWriter(a.summary_fd).write_all(json.dumps(summary).encode())
            os.close(a.summary_fd)
        except OSError:
            pass                 # the harness is gone too: nothing left to tell
    return 0 if summary["status"] == "ok" else 3


if __name__ == "__main__":
    sys.exit(main())
