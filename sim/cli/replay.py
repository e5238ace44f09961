"""`xnav replay FILE`: run the flight software from a recording alone (no truth, no instrument)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from sim.loop.progress import ProgressBar

HELP = "replay a recorded run through the flight software and write its timeline"


def add_arguments(parser) -> None:
    parser.add_argument("recording", help="recording written by `xnav run --record FILE`")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default: out/replay-<scenario name>)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as one JSON object (progress on stderr)")


def run(args) -> int:
    from sim.loop import closed_loop  # lazy: ~0.3 s and `xnav --help` imports this module

    bar = None if args.quiet else ProgressBar("xnav replay", stream=sys.stderr)
    result = closed_loop.replay_file(args.recording, out_dir=Path(args.out) if args.out else None,
                                     progress=None if bar is None else bar.update)
    if bar is not None:
        bar.close()
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"replayed {result['n_cycles']} cycles of {result['scenario']!r} "
          f"(seed {result['seed']}): {result['measurements_accepted']} measurements accepted, "
          f"{result['measurements_rejected_total']} rejected or refused")
    print(f"timeline: {result['timeline']}")
    if "oem" in result:
        print(f"trajectory (CCSDS OEM): {result['oem']}")
    return 0
