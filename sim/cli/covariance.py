"""`xnav covariance [SCENARIO]`: the linear covariance analysis of a scenario, in seconds.

The flight filter's covariance along the scenario's reference trajectory and schedule, with no
photons (`sim.analysis.lincov`), and the true error covariance with the world's differences from
the filter as consider parameters: per-epoch 1-sigma (ICRF norm and RTN), the error budget, the
information share per pulsar, the B-plane after the last TCM, and the covariance mapped to the
Mars B-plane from each epoch of the cruise (`sim.analysis.lincov_bplane`).
"""

from __future__ import annotations

import json
from pathlib import Path

HELP = "linear covariance analysis along the reference cruise (no photons): sigmas in seconds"


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file or packaged name (default: cruise_to_mars)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="change a scenario value (TOML syntax), e.g. instrument.area_cm2=100;"
                             " repeatable")
    parser.add_argument("--days", type=float, default=None, help="override [scenario].days")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default: out/<scenario name>_covariance)")
    parser.add_argument("--ephemeris-errors", action="store_true",
                        help="the realistic world's ephemeris offsets ([truth] ephemeris_error_*"
                             "_km) as consider parameters in the true covariance (about half "
                             "again the time; 1.2 %% of the final position variance on the "
                             "default cruise)")
    parser.add_argument("--toa-model", choices=("fisher", "estimator"), default="fisher",
                        help="TOA noise of a faint dwell (detection not certain): Gaussian at "
                             "the Fisher bound (default), or the flight estimator's simulated "
                             "errors and stated sigmas (~30 s of CPU once per new count, cached)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def load_scenario(args):
    """The scenario of the command line: file or default, --set, --days."""
    from sim.cli.settings import apply_settings
    from sim.scenario import schema

    scn = schema.load(args.scenario) if args.scenario else schema.load_default()
    scn = apply_settings(scn, args.set)
    if getattr(args, "days", None) is not None:
        scn = scn.replace(scenario={"days": args.days})
    return scn


def write_products(out: Path, res, summ: dict, plots: bool) -> dict:
    # lazy: numpy and the analysis (~0.5 s); `xnav --help` imports this module
    import numpy as np

    from ephemeris.constants import C_MPS, DAY_S
    from sim.analysis import lincov_bplane as lb
    from sim.analysis import lincov_products as lp

    out.mkdir(parents=True, exist_ok=True)
    hist = lb.bplane_history(res)
    if hist is not None:
        summ["bplane_mapped"] = lb.summary_rows(hist)
    (out / "covariance.json").write_text(json.dumps(summ, indent=2) + "\n")
    days = (res.t_s - res.inputs.t0_s) / DAY_S
    Pt, Pf = res.P_true, res.P_filter
    rtn = lp.rtn_sigma_m(Pt, res.x_ref) / 1e3
    cols = np.column_stack([days, lp.pos_sigma_m(Pt) / 1e3, lp.pos_sigma_m(Pf) / 1e3, rtn,
                            np.sqrt(np.trace(Pt[:, 3:6, 3:6], axis1=1, axis2=2)),
                            np.sqrt(Pt[:, 6, 6]) / C_MPS * 1e6])
    np.savetxt(out / "sigma.csv", cols, delimiter=",", fmt="%.6g", comments="",
               header="day,pos_sigma_true_km,pos_sigma_filter_km,radial_true_km,"
                      "transverse_true_km,normal_true_km,vel_sigma_true_mps,clock_sigma_true_us")
    paths = {"summary": str(out / "covariance.json"), "sigma_csv": str(out / "sigma.csv")}
    if hist is not None:
        paths["bplane_csv"] = lb.write_csv(hist, out / "bplane.csv")
    if plots:
        paths["plot"] = lp.plot_sigmas(res, out / "covariance.png")
        if hist is not None:
            tcm = [(b.epoch_s - res.inputs.t0_s) / DAY_S for b in res.burns]
            paths["bplane_plot"] = lb.plot(hist, out / "bplane.png", scn_title(res), tcm)
    return paths


def scn_title(res) -> str:
    return f"{res.inputs.scenario.name}: B-plane 3-sigma mapped from each day's knowledge"


def run(args) -> int:
    # lazy: the analysis and the flight parts it runs (~1 s); `xnav --help` imports this module
    from sim.analysis import lincov_products as lp
    from sim.analysis.lincov import run_lincov
    from sim.analysis.lincov_inputs import build_inputs

    scn = load_scenario(args)
    res = run_lincov(build_inputs(scn, ephemeris_errors=args.ephemeris_errors,
                                  toa_model=args.toa_model))
    summ = lp.summary(res)
    out = Path(args.out) if args.out else Path("out") / f"{scn.name}_covariance"
    paths = write_products(out, res, summ, plots=not args.no_plots)
    if args.json:
        print(json.dumps({**summ, "outputs": paths}))
    else:
        print(lp.format_summary(summ))
        print(f"  written: {', '.join(paths.values())}")
    return 0
