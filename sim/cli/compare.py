"""`xnav compare RUN_A RUN_B`: two `xnav run` output folders side by side."""

from __future__ import annotations

import json

HELP = "compare two run output folders: their figures in one table, overlaid error and NIS plots"


def add_arguments(parser) -> None:
    parser.add_argument("run_a", metavar="RUN_A", help="an `xnav run` output folder")
    parser.add_argument("run_b", metavar="RUN_B", help="another")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="write compare_position_error.png and compare_nis.png here "
                             "(none unless asked)")
    parser.add_argument("--json", action="store_true", help="print the table as one JSON object")


def run(args) -> int:
    from sim.analysis import compare  # lazy: numpy and csv reading; `xnav --help` imports this

    a, b = compare.load_run(args.run_a), compare.load_run(args.run_b)
    plots = []
    if args.out:
        from pathlib import Path

        from sim.cli.paths import check_outputs_apart

        # the plots may not land in (or around) a run folder they read
        check_outputs_apart({"--out": args.out}, {"RUN_A": args.run_a, "RUN_B": args.run_b})

        Path(args.out).mkdir(parents=True, exist_ok=True)
        plots = compare.figures(args.out, a, b)
    if args.json:
        rows = {label: {"unit": unit, "a": fa, "b": fb, "b_minus_a": d}
                for label, unit, fa, fb, d in compare.table(a, b)}
        print(json.dumps({"a": a["name"], "b": b["name"], "worlds": compare.world_kinds(a, b),
                          "table": rows, "plots": plots}))
    else:
        print(compare.format_table(a, b))
        print("plots: " + (", ".join(plots) if plots else "none (--out DIR)"))
    return 0
