"""`xnav toa`: simulated dwells of one pulsar through the flight TOA code (the paper's Table 1),
or, with --events, TOAs from a real OGIP event file (`sim.cli.toa_real`)."""

from __future__ import annotations

import json
import math
import sys

from sim.cli.toa_real import add_real_data_arguments, run_real_data

HELP = ("simulate TOA dwells of one pulsar through the flight TOA estimator (Table 1), or "
        "estimate TOAs from a real event file (--events)")


def add_arguments(parser) -> None:
    parser.add_argument("--pulsar", help="pulsar name as in the paper, e.g. B1937+21 "
                        "(simulated dwells; required without --events)")
    parser.add_argument("--tobs", type=float, metavar="SECONDS",
                        help="dwell (observation) time in seconds (simulated dwells)")
    parser.add_argument("--trials", type=int, default=200, help="number of simulated dwells")
    parser.add_argument("--instrument", choices=("focusing", "collimated"), default="focusing")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--mode", choices=("auto", "events", "binned"), default="auto",
                        help="full photon-event chain, binned-phase equivalent, or auto")
    parser.add_argument("--inputs", choices=("table1", "catalogue"), default="table1",
                        help="effective inputs inferred from Table 1's analytic focusing column "
                             "(sim/data/xray_inputs.toml) or the public catalogue values")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_real_data_arguments(parser)


def run(args) -> int:
    if args.events:
        return run_real_data(args)
    # lazy: the TOA simulator costs ~0.5 s and `xnav --help` imports this module
    from sim.analysis.toa_statistics import progress_printer, simulate_toa
    from sim.cli.checks import FlagError

    if not args.pulsar or args.tobs is None:
        raise FlagError("--pulsar and --tobs are required for simulated dwells "
                        "(or give --events FILE --par FILE for real data)")
    if not (args.tobs > 0 and math.isfinite(args.tobs)):
        raise FlagError(f"--tobs must be a positive number of seconds, got {args.tobs}")
    if args.trials < 1:
        raise FlagError(f"--trials must be >= 1, got {args.trials}")
    progress = progress_printer(f"xnav toa {args.pulsar}") if sys.stderr.isatty() or \
        args.trials >= 200 else None
    res = simulate_toa(args.pulsar, args.tobs, args.trials, instrument=args.instrument,
                       seed=args.seed, mode=args.mode, inputs=args.inputs, progress=progress)
    if args.json:
        print(json.dumps(res))
        return 0

    def fmt(x, unit="km"):
        return "n/a" if x is None else f"{x:.3g} {unit}"
    print(f"{res['pulsar']}  Tobs {res['tobs_s']:g} s  {res['instrument']}  {res['trials']} trials"
          f"  ({res['mode']} mode, {res['inputs']} inputs)")
    print(f"  mean counts: source {res['source_counts_mean']:.1f}, background "
          f"{res['background_counts_mean']:.1f}")
    print(f"  range error: simulated {fmt(res['range_error_km_simulated'])}, Fisher "
          f"{fmt(res['range_error_km_fisher'])}, analytic {fmt(res['range_error_km_analytic'])}")
    print(f"  bias {fmt(res['bias_km'])}, rms {fmt(res['range_error_km_rms'])}, detection rate "
          f"{res['detection_rate']:.2f}  {res['status_counts']}")
    return 0
