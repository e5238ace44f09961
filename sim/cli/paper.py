"""`xnav paper`: the paper's Tables 1-5, our value beside every published cell."""

from __future__ import annotations

import json

HELP = "reproduce the paper's Tables 1-5 (ours, paper, ratio, notes)"


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print a JSON list of cells "
                             "{table,row,column,unit,paper,ours,ratio,note}")
    parser.add_argument("--trials", type=int, default=20_000,
                        help="Monte Carlo trials of Equation 2 per case "
                             "(paper: 100; default 20000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--instrument", choices=("simulated", "paper", "analytic"),
                        default="simulated",
                        help="instrument range errors for Tables 2-5: our simulate_toa for the "
                             "paper's five simulated pulsars (default), the paper's own Table 1 "
                             "values, or the analytic formula")
    parser.add_argument("--toa-trials", type=int, default=100,
                        help="simulate_toa trials per pulsar and Tobs (default 100)")
    parser.add_argument("--published-position-errors", action="store_true",
                        help="use B1821-24's astrometric error as printed in Table 1 (6.01 mas) "
                             "instead of the 0.601 mas the paper's budgets imply")


def _fmt(value) -> str:
    if value is None:
        return "-"
    if value == 0:
        return "0"
    a = abs(value)
    if 1e-2 <= a < 1e4:
        return f"{value:.3g}"
    return f"{value:.2e}"


def run(args) -> int:
    # lazy: the paper modules cost ~0.8 s (pulsar catalogue, TOA simulator); every subcommand
    # module is imported by `xnav --help`
    from sim.analysis.error_budget import BudgetInputError
    from sim.analysis.paper import compute_cells

    if args.trials < 2:
        raise BudgetInputError(f"--trials must be at least 2, got {args.trials}")
    instrument = args.instrument
    cells = compute_cells(instrument=instrument, trials=args.trials, seed=args.seed,
                          toa_trials=args.toa_trials,
                          published_position_errors=args.published_position_errors)
    if args.json:
        print(json.dumps([c.as_dict() for c in cells], indent=1))
        return 0

    titles = {"1": "Table 1: pulsar parameters and range errors",
              "2": "Table 2: budgets at 1 AU, single pulsar and three-pulsar sets",
              "3": "Table 3: budget at 1 AU, four-pulsar set",
              "4": "Table 4: absolute navigation, PVT uncertainties and DOP",
              "5": "Table 5: delta correction, single pulsar"}
    print(f"Instrument range errors for Tables 2-5: {instrument}; {args.trials} Monte Carlo "
          f"trials, seed {args.seed}. Frame: ecliptic J2000. Ratio = ours / paper.")
    for table, title in titles.items():
        rows = [c for c in cells if c.cell.table == table]
        notes: dict[str, int] = {}
        print(f"\n{title}")
        wr = max(len(c.cell.row) for c in rows)
        wc = max(len(c.cell.column) for c in rows)
        print(f"  {'row':<{wr}}  {'column':<{wc}}  {'unit':<4} {'paper':>9} {'ours':>9} "
              f"{'ratio':>6}  note")
        for c in rows:
            mark = ""
            if c.note:
                mark = f"[{notes.setdefault(c.note, len(notes) + 1)}]"
            ratio = "-" if c.ratio is None else f"{c.ratio:.2f}"
            print(f"  {c.cell.row:<{wr}}  {c.cell.column:<{wc}}  {c.cell.unit:<4} "
                  f"{_fmt(c.cell.paper):>9} {_fmt(c.ours):>9} {ratio:>6}  {mark}")
        for text, number in notes.items():
            print(f"  [{number}] {text}")
    return 0
