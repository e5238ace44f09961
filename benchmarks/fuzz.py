"""Fuzz every reader and command of xnav with oracles that can see a wrong answer.

One module per input class in `benchmarks/fuzzing/` (each says its generator and its oracle):
par files (finite phase, comment and F0 invariants, PINT on a seeded 1 % sample), OGIP event
files and orbit files (astropy's reading of the same header; Earth-orbit physics), CCSDS OEM
(solar-system physics, velocities against finite differences, the trajectory flown), .tim
files (PINT's reader, astropy's MJD), scenarios (equivalent edits change nothing, written values
are not dropped), checkpoints with a valid CRC (restored only if physically valid), event
packets and recordings (the sender's bytes), the `xnav` command in subprocesses (inputs
never overwritten, `par convert` against PINT, dask schedulers that answer garbage), and in
process: multi-segment OEMs (a hand parse per CCSDS 502.0-B-3, physics, joins), `xnav phases`
and `xnav template` (PINT's phases of astropy's times; Fermi FT1 and FT2 files read by PINT), `xnav compare` (json and numpy's
reading) and `xnav run --truth-oem` (the scenario's start, physics, the run's own outputs).

Outcomes per class (benchmarks/fuzzing/outcomes.py): clear_error, ran_ok (accepted and the
oracle agreed), traceback, hang, silently_wrong (accepted and the oracle disagreed),
wrong_refusal (a valid, equivalent input refused), with up to four examples of each of the last
four. Seeded (numpy, --seed 13): the same inputs every run.

    python benchmarks/fuzz.py --json [--quick] [--par N] [--events N] ... [--cli N]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.fuzzing.outcomes import CLASSES  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402

# inputs per class: the in-process ones high, the subprocess ones low (one core, < 30 min)
FULL = {"par": 110_000, "packets": 75_000, "scenarios": 5_000, "tim": 6_000, "oem": 3_000,
        "events": 1_500, "orbits": 1_500, "checkpoints": 4_000, "recordings": 200, "cli": 110,
        "oem_segments": 3_000, "phases": 600, "template": 600, "compare": 3_000,
        "truth_oem": 150, "phases_fermi": 600}
QUICK = {"par": 600, "packets": 500, "scenarios": 120, "tim": 100, "oem": 60, "events": 30,
         "orbits": 30, "checkpoints": 100, "recordings": 0, "cli": 0, "oem_segments": 10,
         "phases": 2, "template": 2, "compare": 6, "truth_oem": 1, "phases_fermi": 2}


def runners(args, work: Path):
    """(class name, callable(n, rng) -> Tally), cheapest first."""
    from benchmarks.fuzzing import (checkpoint, cli, compare, events, oem, oem_segments, orbit,
                                    packets, par, phases, phases_fermi, recordings, scenarios,
                                    template, tim, truth_oem)

    return [
        ("packets", packets.fuzz_packets),
        ("par", lambda n, rng: par.fuzz_par(n, rng, pint_fraction=args.pint_fraction)),
        ("scenarios", scenarios.fuzz_scenarios),
        ("tim", lambda n, rng: tim.fuzz_tim(n, rng, work)),
        ("oem", lambda n, rng: oem.fuzz_oem(n, rng, work)),
        ("events", lambda n, rng: events.fuzz_events(n, rng, work)),
        ("orbits", lambda n, rng: orbit.fuzz_orbits(n, rng, work)),
        ("checkpoints", checkpoint.fuzz_checkpoints),
        ("recordings", lambda n, rng: recordings.fuzz_recordings(n, rng, work)),
        ("cli", lambda n, rng: cli.fuzz_cli(n, rng, work, args.cli_timeout_s)),
        # the commands added later, in process; after the others so that their streams stay
        ("oem_segments", lambda n, rng: oem_segments.fuzz_oem_segments(n, rng, work)),
        ("phases", lambda n, rng: phases.fuzz_phases(n, rng, work, args.cli_timeout_s)),
        ("template", lambda n, rng: template.fuzz_template(n, rng, work, args.cli_timeout_s)),
        ("compare", lambda n, rng: compare.fuzz_compare(n, rng, work, args.cli_timeout_s)),
        ("truth_oem", lambda n, rng: truth_oem.fuzz_truth_oem(n, rng, work,
                                                              2 * args.cli_timeout_s)),
        ("phases_fermi", lambda n, rng: phases_fermi.fuzz_phases_fermi(n, rng, work,
                                                                       args.cli_timeout_s)),
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on one line")
    ap.add_argument("--quick", action="store_true", help="a small seeded run (the test's)")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--pint-fraction", type=float, default=0.01,
                    help="share of accepted par files also compared with PINT")
    ap.add_argument("--cli-timeout-s", type=float, default=60.0)
    for name in FULL:
        ap.add_argument(f"--{name.replace('_', '-')}", dest=name, type=int, default=None,
                        help=f"inputs (default {FULL[name]})")
    args = ap.parse_args(argv)
    counts = {k: (QUICK if args.quick else FULL)[k] if getattr(args, k) is None
              else getattr(args, k) for k in FULL}
    configure_astropy()
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    result, t0 = {}, time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, run) in enumerate(runners(args, Path(tmp))):
            if counts[name] <= 0:
                continue
            rng = np.random.default_rng([args.seed, i])     # one stream per class
            t = time.perf_counter()
            result[name] = run(counts[name], rng).to_json(time.perf_counter() - t)
    total = {k: sum(r[k] for r in result.values()) for k in CLASSES}
    total["inputs"] = sum(total.values())
    result["total"] = total
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
