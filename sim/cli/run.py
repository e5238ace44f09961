"""`xnav run [SCENARIO]`: the closed-loop navigation run, the main job."""

from __future__ import annotations

import contextlib
import json
import sys

from sim.loop.progress import ProgressBar, show_cache_builds

HELP = "run a closed-loop navigation scenario (default: the embedded cruise to Mars)"


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file or packaged name (default: cruise_to_mars)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default: out/<scenario name>)")
    parser.add_argument("--seed", type=int, default=None, help="override [scenario].seed")
    parser.add_argument("--days", type=float, default=None, help="override [scenario].days")
    parser.add_argument("--record", default=None, metavar="FILE",
                        help="also record everything the flight software received (FITS)")
    parser.add_argument("--truth-oem", default=None, metavar="FILE.oem",
                        help="also write the truth's trajectory as a CCSDS OEM (KVN; SSB, ICRF, "
                             "TDB) at the epochs of the estimate's trajectory.oem")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as one JSON object (progress on stderr)")


def run(args) -> int:
    # lazy: the closed loop, the scenario schema and the summary cost ~0.35 s; `xnav --help`
    # imports this module
    from sim.analysis.arrival import format_arrival
    from sim.analysis.figure_worker import figures_in_worker
    from sim.formats.deferred_writes import writes_deferred
    from sim.cli.checks import out_dir_for
    from sim.analysis.summary import format_summary, json_safe
    from sim.loop import closed_loop
    from sim.scenario import schema as scenario

    scn = scenario.load(args.scenario) if args.scenario else scenario.load_default()
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.days is not None:
        changes["days"] = args.days
    if changes:
        scn = scn.replace(scenario=changes)
    out = out_dir_for(args, scn.name)
    for flag, path in (("--truth-oem", args.truth_oem), ("--record", args.record)):
        if path:
            _check_output_path(flag, path, scn, out)
    bar = None if args.quiet else ProgressBar(f"xnav run {scn.name}", stream=sys.stderr)
    if bar is not None:
        show_cache_builds(sys.stderr)
    # the figures drawn by a forked worker (it imports matplotlib during the simulation), the
    # CSV files and OEM formatted here meanwhile: every product written when the block ends
    with (figures_in_worker() if not args.no_plots else contextlib.nullcontext()), \
            writes_deferred():
        result = closed_loop.run_scenario(scn, out_dir=out, record_path=args.record,
                                          plots=not args.no_plots,
                                          progress=None if bar is None else bar.update)
    if bar is not None:
        bar.close()
    if args.truth_oem:
        from sim.loop.truth_export import write_truth_oem  # lazy: with the closed loop

        write_truth_oem(args.truth_oem, result)
        result.outputs["truth_oem"] = str(args.truth_oem)
    if args.json:
        print(json.dumps(json_safe({**result.summary, "out": str(out), **result.outputs})))
    else:
        print(format_summary(result.summary, out))
        if args.truth_oem:
            print(f"truth trajectory (CCSDS OEM) in {args.truth_oem}")
        if "arrival" in result.summary:
            print(format_arrival(result.summary["arrival"]))
    return 0


# what `xnav run` itself writes into its output folder (sim.loop.closed_loop)
RUN_PRODUCTS = ("summary.json", "timeline.csv", "truth_errors.csv", "trajectory.oem")


def _check_output_path(flag: str, path: str, scn, out) -> None:
    """--truth-oem / --record may not be the scenario's own trajectory.oem_file (the truth it
    reads: equal, holding or inside it) nor one of the products the run writes into --out (both
    were silently overwritten, the input or the recording lost)."""
    from pathlib import Path

    from sim.cli.checks import FlagError
    from sim.cli.paths import check_outputs_apart

    target = Path(path).resolve()
    if target.parent == Path(out).resolve() and (target.name in RUN_PRODUCTS
                                                  or target.suffix.lower() == ".png"):
        raise FlagError(f"{flag} {path}: the run writes its own {target.name} there; "
                        "give another name")
    if scn.trajectory.kind == "oem" and scn.trajectory.oem_file:
        from sim.scenario.specs import truth_spec
        from sim.truth.world import oem_path

        check_outputs_apart({flag: path},
                            {"trajectory.oem_file": str(oem_path(truth_spec(scn)))})
