"""`xnav budget`: the paper's uncertainty analysis (Equation 2) for any pulsar set and state."""

from __future__ import annotations

import json

from ephemeris.constants import AU_M

HELP = "navigation uncertainty budget (paper's Equation 2) for any pulsar set and craft state"


def add_arguments(parser) -> None:
    parser.description = (
        "Monte Carlo of the paper's Equation 2: PDOP/GDOP and the 1-sigma position, velocity, "
        "clock offset and clock drift, with the contribution of each error source (instrument "
        "TOA, timing model after its update window of 3 months for MSPs or 3 days for young "
        "pulsars, pulsar direction). One pulsar: delta correction along its direction; three: "
        "absolute navigation with a good clock; four or more: clock offset estimated. "
        "Coordinates are ecliptic J2000 (x to the equinox), SSB origin, as in the paper.")
    parser.add_argument("--pulsars", required=True,
                        help="comma-separated names, e.g. B1937+21,B1821-24,J0437-4715")
    parser.add_argument("--tobs", type=float, required=True, metavar="SECONDS",
                        help="observation time per pulsar (s)")
    parser.add_argument("--position-au", required=True, metavar="X,Y,Z",
                        help="craft position from the SSB, ecliptic J2000 (AU)")
    parser.add_argument("--velocity-kms", default="0,0,0", metavar="VX,VY,VZ",
                        help="craft velocity, ecliptic J2000 (km/s; default 0,0,0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--trials", type=int, default=20_000,
                        help="Monte Carlo trials (default 20000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--instrument", choices=("simulated", "analytic", "paper"),
                        default="simulated",
                        help="instrument range errors: simulate_toa for the paper's five "
                             "simulated pulsars and the analytic formula for the others "
                             "(default), the analytic formula for all, or the paper's Table 1 "
                             "values (Tobs 5e3 or 5e4 s only)")
    parser.add_argument("--toa-trials", type=int, default=100,
                        help="simulate_toa trials per pulsar (default 100)")
    parser.add_argument("--clock", choices=("auto", "estimate", "good"), default="auto",
                        help="estimate the clock offset (needs 4 pulsars) or assume a good clock; "
                             "auto: estimate with four or more pulsars")
    parser.add_argument("--paper-astrometry", action="store_true",
                        help="use the astrometric errors the paper's budgets imply (B1821-24: "
                             "0.601 mas instead of Table 1's 6.01 mas)")


def _vector(text: str, option: str):
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np

    from sim.cli.checks import FlagError  # lazy: it loads the scenario schema (~0.17 s)

    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise FlagError(f"{option} {text!r}: expected three comma-separated numbers") from None
    if len(values) != 3 or not all(np.isfinite(values)):
        raise FlagError(f"{option} {text!r}: expected three finite comma-separated numbers")
    return np.array(values)


def run(args) -> int:
    # lazy: the budget and paper modules cost ~0.5 s (pulsar catalogue, TOA simulator); every
    # subcommand module is imported by `xnav --help`
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np

    from sim.analysis.error_budget import (BudgetInputError, catalogue_terms, propagate,
                                           resolve_pulsars)
    from sim.analysis.paper import SimulatedInstrument, instrument_source
    from sim.analysis.paper_tables import EFFECTIVE_POSITION_ERROR_MAS

    names = [n.strip() for n in args.pulsars.split(",") if n.strip()]
    if not names:
        raise BudgetInputError("--pulsars: give at least one pulsar name")
    resolve_pulsars(names)                                   # unknown names: clear error first
    if not args.tobs > 0:
        raise BudgetInputError(f"--tobs must be positive, got {args.tobs}")
    r = _vector(args.position_au, "--position-au") * AU_M
    v = _vector(args.velocity_kms, "--velocity-kms") * 1e3
    source = args.instrument
    instrument = instrument_source(source, trials=args.toa_trials, seed=args.seed)
    terms = catalogue_terms(names, args.tobs, instrument,
                            position_error_mas=EFFECTIVE_POSITION_ERROR_MAS
                            if args.paper_astrometry else None)
    clock = {"auto": None, "estimate": True, "good": False}[args.clock]
    budget = propagate(terms, args.tobs, r, v, trials=args.trials,
                       rng=np.random.default_rng(args.seed), estimate_clock=clock)
    labels = {}
    for t in terms:
        if isinstance(instrument, SimulatedInstrument):
            labels[t.name] = instrument.labels.get((t.name, float(args.tobs)), source)
        else:
            labels[t.name] = {"analytic": "analytic formula", "paper": "paper Table 1"}[source]
    doc = budget.as_dict()
    doc["frame"] = "ecliptic J2000, SSB origin"
    doc["position_au"] = (r / AU_M).tolist()
    doc["velocity_kms"] = (v / 1e3).tolist()
    doc["inputs"] = {t.name: {"instrument_range_error_km": t.instrument_sigma_m / 1e3,
                              "instrument_source": labels[t.name],
                              "timing_model_range_error_km": t.timing_model_sigma_m / 1e3,
                              "position_error_mas": t.position_error_rad / (np.pi / 648e6)}
                     for t in terms}
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0

    mode = {"delta": "delta correction along the pulsar direction",
            "absolute": "absolute navigation, good clock",
            "absolute_clock": "absolute navigation, clock offset estimated"}[budget.mode]
    print(f"{', '.join(names)}: {mode}; Tobs = {args.tobs:g} s; r = {args.position_au} AU, "
          f"v = {args.velocity_kms} km/s (ecliptic J2000); {args.trials} trials, seed {args.seed}")
    if budget.pdop is not None:
        print(f"PDOP = {budget.pdop:.3f}" + (f", GDOP = {budget.gdop:.3f}"
                                              if budget.gdop is not None else ""))
    print("inputs (1-sigma range errors):")
    for name, d in doc["inputs"].items():
        print(f"  {name:<11} instrument {d['instrument_range_error_km']:9.3g} km "
              f"({d['instrument_source']}), "
              f"timing model {d['timing_model_range_error_km']:8.3g} km, "
              f"astrometry {d['position_error_mas']:.3g} mas")
    head = f"  {'source':<28} {'position km':>12} {'velocity m/s':>13}"
    if budget.mode == "absolute_clock":
        head += f" {'clock s':>10} {'drift s/s':>10}"
    print(head)
    for name, c in budget.contributions.items():
        line = f"  {name:<28} {c.position_m / 1e3:12.4g} {c.velocity_mps:13.4g}"
        if budget.mode == "absolute_clock":
            line += f" {c.clock_offset_s:10.3g} {c.clock_drift:10.3g}"
        print(line)
    return 0
