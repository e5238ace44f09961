"""`xnav hil [SCENARIO]`: a short closed loop with the instrument and the FSW in two processes.

Registered with the `xnav` command through the ``xnav.commands`` entry point (pyproject.toml),
so the simulator's command line never imports this package.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

from ephemeris.constants import DAY_S
from ephemeris.errors import InputError
from sim.loop.progress import ProgressBar

HELP = ("hardware-in-the-loop stub: instrument and flight software in two processes over a "
        "loopback packet link, with optional fault injection")

DEFAULT_SCENARIO = "short_consistency"
DEFAULT_DAYS = 2.0


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help=f"scenario TOML file or packaged name (default: {DEFAULT_SCENARIO})")
    parser.add_argument("--days", type=float, default=None,
                        help=f"override [scenario].days (default for the packaged default "
                             f"scenario: {DEFAULT_DAYS:g})")
    parser.add_argument("--seed", type=int, default=None, help="override [scenario].seed")
    parser.add_argument("--faults", default=None, metavar="SPEC",
                        help="faults on the instrument link, e.g. 'bitflip=0.01,drop=0.01,"
                             "truncate=0.01,garbage=0.01,duplicate=0.01,stall=0.005,stall_s=0.3' "
                             "(rates per packet)")
    parser.add_argument("--fault-seed", type=int, default=None,
                        help="seed of the fault injector (default: the scenario seed)")
    parser.add_argument("--link", choices=("pipe", "tcp"), default="pipe",
                        help="os.pipe pairs or one TCP connection on 127.0.0.1 (default pipe)")
    parser.add_argument("--pace", type=float, default=0.0, metavar="S",
                        help="wall seconds the instrument spreads each cycle over "
                             "(default 0: as fast as possible)")
    parser.add_argument("--cycle-timeout", type=float, default=10.0, metavar="S",
                        help="FSW host deadline for a cycle's end mark (default 10 s)")
    parser.add_argument("--compare", action="store_true",
                        help="also run the in-process closed loop and report whether the HIL "
                             "navigation records equal it bit for bit")
    parser.add_argument("--watchdog", type=float, default=5.0, metavar="S",
                        help="FSW host watchdog: a silent instrument link (no packet, no "
                             "heartbeat) this long is a lost instrument (default 5 s)")
    parser.add_argument("--kill-fsw-at-day", type=float, default=None, metavar="D",
                        help="SIGKILL the FSW host process at day D of the run; a new host "
                             "restores the checkpoint file the dead one kept (or cold-starts "
                             "from the ground's state) and goes on (replaces the scenario's "
                             "faults.reset_days, which are FSW host kills in HIL)")
    parser.add_argument("--restart-checkpoint", choices=("last", "corrupted", "none"),
                        default=None,
                        help="what a restarted FSW host finds: the last checkpoint, it with one "
                             "byte flipped, or none (default: the scenario's "
                             "faults.reset_checkpoint)")
    parser.add_argument("--records", default=None, metavar="FILE.npy",
                        help="write the navigation records received (up to a fault) here")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


# the counters shown (the link status's bookkeeping ones - octets read, read errors, end of
# stream, mark copies, refused packets - are left out of the report)
_NOT_SHOWN = ("bytes_read", "read_errors", "eof", "bad_event_packets", "cycle_ends")


def _shown_counters():
    from hil_stub.event_packets import LINK_STATUS_NAMES  # lazy: ~25 ms, not for `xnav --help`

    return tuple(n for n in LINK_STATUS_NAMES if n not in _NOT_SHOWN)


def run(args) -> int:
    # lazy: the harness, the closed loop and the scenario schema cost ~0.35 s; `xnav --help`
    # imports this module (entry point)
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np
    from hil_stub.faults import parse_spec

    from hil_stub.harness import run_hil
    from hil_stub.restart_plan import resets_as_run
    from sim.loop import closed_loop
    from sim.scenario import schema as scenario

    spec = parse_spec(args.faults)        # a bad spec fails here, before any process starts
    scn = scenario.load(args.scenario or DEFAULT_SCENARIO)
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.days is not None:
        changes["days"] = args.days
    elif args.scenario is None:
        changes["days"] = DEFAULT_DAYS
    if changes:
        scn = scn.replace(scenario=changes)
    scn = _with_fsw_kill(scn, args.kill_fsw_at_day, args.restart_checkpoint)
    fault_seed = scn.seed if args.fault_seed is None else args.fault_seed
    bar = None
    if not args.json:
        bar = ProgressBar(f"xnav hil {scn.name}", stream=sys.stderr)
    if not (args.watchdog == args.watchdog and 0.5 < args.watchdog <= 3600):
        raise InputError(f"--watchdog {args.watchdog}: must be > 0.5 s (the heartbeat period) "
                         f"and <= 3600 s")
    res = run_hil(scn, fault_spec=spec, fault_seed=fault_seed, link=args.link, pace_s=args.pace,
                  cycle_timeout_s=args.cycle_timeout, watchdog_s=args.watchdog,
                  progress=None if bar is None else bar.update)
    if bar is not None:
        bar.close()
    if args.records:
        np.save(args.records, res.records)
    if res.status != "ok":
        return _report_fault(args, scn, res)
    inst = {k: v for k, v in res.instrument.items() if k != "command_link"}
    out = {"scenario": scn.name, "seed": scn.seed, "days": scn.days, "link": args.link,
           "faults": spec.to_string(), "fault_seed": fault_seed, "cycles": res.received_cycles,
           "wall_s": res.wall_s, "instrument": inst,
           "fsw_link": {k: int(res.link.get(k, 0)) for k in _shown_counters()},
           "nav": res.summary}
    if res.restarts:
        out["restarts"] = res.restarts
    if args.compare:
        with tempfile.TemporaryDirectory(prefix="xnav-hil-ref-") as d:
            # recording makes the in-process loop hand uplinks through the same codec; the
            # resets at the cycles the HIL hosts really restarted at
            ref = closed_loop.simulate(resets_as_run(scn, res.restarts),
                                       record_path=Path(d) / "ref.fits")
        out["bitwise_equal_to_closed_loop"] = bool(ref.records.tobytes() == res.records.tobytes())
        out["closed_loop_pos_err_rms_km"] = ref.summary["pos_err_rms_km"]
    if args.json:
        print(json.dumps(out))
        return 0
    f, i, s = out["fsw_link"], inst, res.summary
    lines = [
        f"xnav hil {scn.name}  seed {scn.seed}  {scn.days:g} days  link {args.link}  "
        f"faults {out['faults']}  ({res.received_cycles} cycles in {res.wall_s:.1f} s wall)",
        f"instrument: {i.get('packets_sent', 0)} packets, {i.get('events_sent', 0)} events sent"
        + ("; injected " + ", ".join(f"{k[9:]} {v}" for k, v in i.items()
                                    if k.startswith("injected_") and v) if spec.any else ""),
        f"FSW driver: {f['packets_ok']} packets ok, {f['events_received']} events; "
        f"sync losses {f['sync_losses']} (bad header {f['bad_header']}, bad CRC {f['bad_crc']}, "
        f"incomplete {f['incomplete']}; truncated {f['truncated']}), "
        f"{f['bytes_discarded']} octets discarded",
        f"            packets lost {f['packets_lost']} ({f['seq_gaps']} gaps), duplicates "
        f"{f['duplicates']}, out of sequence {f['out_of_sequence']}, events lost "
        f"{f['events_lost']}, stale {f['stale_packets']}; link stalls {f['link_stalls']}, "
        f"cycle timeouts {f['cycle_timeouts']}, max wait {f['max_wait_us'] / 1e3:.1f} ms",
        f"events: instrument sent {f['instrument_events_sent']} = received "
        f"{f['events_received']} + stale {f['events_stale']} + lost on the link "
        f"{f['events_lost_link']} (of those received, {f['events_overflow']} overflowed the "
        f"ring); heartbeats {f['heartbeats']}; uplinks refused {f['uplinks_refused']}",
        f"navigation: {s['measurements_accepted']} measurements accepted; position error RMS "
        f"{s['pos_err_rms_km']:.2f} km, max {s['pos_err_max_km']:.2f} km; velocity RMS "
        f"{s['vel_err_rms_mps'] * 1e3:.3f} mm/s; clock RMS {s['clock_err_rms_us']:.3f} us; "
        f"NEES mean {s['nees_mean']:.2f} ({s['nees_dof']} states)",
    ]
    lines += [_restart_line(r) for r in res.restarts]
    if args.compare:
        lines.append("in-process closed loop: records "
                     + ("equal bit for bit" if out["bitwise_equal_to_closed_loop"] else "DIFFER"))
    print("\n".join(lines))
    return 0


# exit statuses of `xnav hil` after a process fault (2 stays the CLI's input error)
EXIT_STATUS = {"instrument_lost": 3, "ground_lost": 4, "fsw_lost": 5}


def _report_fault(args, scn, res) -> int:
    """One line (or one JSON object) for a run ended by a process fault; its exit status."""
    kept = f"{res.received_cycles} cycles of records kept" + (
        f" in {args.records}" if args.records else "")
    if args.json:
        print(json.dumps({"scenario": scn.name, "status": res.status, "error": res.error,
                          "cycles": res.received_cycles, "records": args.records,
                          "restarts": res.restarts,
                          "fsw_link": {k: int(res.link.get(k, 0)) for k in _shown_counters()},
                          "instrument": {k: v for k, v in res.instrument.items()
                                         if k != "command_link"}}))
    print(f"xnav hil: {res.status}: {res.error} ({kept})", file=sys.stderr)
    return EXIT_STATUS[res.status]


def _with_fsw_kill(scn, day, checkpoint):
    """The scenario with `--kill-fsw-at-day` / `--restart-checkpoint` applied (validated)."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    from flightnav.cycle_grid import whole_cycles

    from sim.loop.closed_loop import n_cycles_for  # lazy: ~0.3 s, not for `xnav --help`

    changes = {} if checkpoint is None else {"reset_checkpoint": checkpoint}
    if day is not None:
        n = n_cycles_for(scn)
        cycle_s = scn.filter.cycle_s
        k = whole_cycles(day * DAY_S, cycle_s) if math.isfinite(day) else -1
        if not (0.0 < day < scn.days and 1 <= k < n):
            raise InputError(f"--kill-fsw-at-day {day:g}: not inside the run (a cycle after the "
                             f"first and before the last of its {n} cycles of {cycle_s:g} s, "
                             f"0 < D < {scn.days:g} days)")
        changes["reset_days"] = [float(day)]
    return scn.replace(faults=changes) if changes else scn


def _restart_line(r: dict) -> str:
    """One line per flight-host kill and restart."""
    if "restore_status" not in r:
        what = "no report from the new host"
    elif r["restore_status"] == 0:
        what = f"checkpoint of cycle {r['checkpoint_cycle']} restored"
    else:
        found = (f"refused ({r['restore_status_name']})" if r["checkpoint_found"]
                 else "absent")
        what = f"checkpoint {found}: cold start from the ground's state"
    return (f"FSW host killed after cycle {r['last_record_before_kill']} (reset at cycle "
            f"{r['kill_cycle']}), restarted at cycle {r['k_now']}: {what}; uplinks resent "
            f"{r.get('uplinks_resent', 0)} (refused {r.get('uplinks_refused', 0)}), "
            f"{r.get('events_dropped_at_sync', 0)} events of the dead host's cycle dropped at the "
            f"re-sync; {r.get('outage_s', float('nan')):.1f} s wall from the kill to the next "
            f"record")
