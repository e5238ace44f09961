"""`xnav ensemble [SCENARIO] [--seeds N]`: the scenario over many seeds, for sizing and consistency.

One run says little about a filter whose errors are correlated over months; the ensemble gives
the spread of the figures a mission is sized on (position and velocity RMS per run) and the
ensemble NEES / NIS tests of Bar-Shalom et al. 2001, 5.4 (docs/physics.md section 8): at each epoch
the mean over runs against its 95% chi-square interval.
"""

from __future__ import annotations

import json
import os
import sys

from ephemeris.constants import DAY_S
from sim.loop.progress import ProgressBar, show_cache_builds

HELP = "run a scenario over many seeds: spread of the errors, ensemble NEES and NIS tests"

ENGINES = ("process", "dask", "serial")

PER_RUN_KEYS = ("seed", "pos_err_rms_km", "pos_err_max_km", "vel_err_rms_mps", "clock_err_rms_us",
                "nees_mean", "nis_mean", "measurements_accepted", "measurements_rejected")


def _cores() -> int:
    return os.cpu_count() or 1


def parse_seeds(text: str) -> list[int]:
    """'6' -> seeds 1..6; '3-8' -> 3..8; '1,4,9' -> those."""
    from sim.cli.checks import FlagError  # lazy: it loads the scenario schema (~0.17 s)

    text = text.strip()
    try:
        if "," in text:
            seeds = [int(s) for s in text.split(",") if s.strip()]
        elif "-" in text:
            lo, hi = text.split("-", 1)
            seeds = list(range(int(lo), int(hi) + 1))
        else:
            seeds = list(range(1, int(text) + 1))
    except ValueError:
        raise FlagError(f"--seeds {text!r}: expected a count (6), a range (3-8) or a list "
                        "(1,4,9)") from None
    if not seeds:
        raise FlagError(f"--seeds {text!r}: no seeds; give at least one (e.g. --seeds 6)")
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise FlagError(f"--seeds {text!r}: no seeds, a negative seed or a seed repeated")
    return seeds


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file or packaged name (default: cruise_to_mars)")
    parser.add_argument("--seeds", default="6",
                        help="a count (6: seeds 1-6), a range (3-8) or a list (1,4,9); default 6")
    parser.add_argument("--days", type=float, default=None, help="override [scenario].days")
    parser.add_argument("--engine", choices=ENGINES, default="process",
                        help="where members run: process (a local process pool, the default), "
                             "dask (dask.distributed: a local cluster, or --scheduler), serial")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="dask scheduler address, e.g. tcp://host:8786 (only with --engine "
                             "dask; default: a local cluster sized by --processes)")
    parser.add_argument("--processes", type=int, default=None,
                        help="local worker processes (process pool or dask local cluster); "
                             f"default: the machine's cores (os.cpu_count(), here {_cores()})")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default: out/<scenario name>_ensemble)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def summarise(ens: dict) -> dict:
    """Per-run figures, their spread, and the ensemble NEES / NIS tests."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np

    from sim.analysis import consistency as analysis  # lazy: scipy.stats, ~0.5 s at start-up

    runs = [{k: s[k] for k in PER_RUN_KEYS} | {"dwells_by_pulsar": s.get("dwells_by_pulsar")}
            for s in ens["summaries"]]
    pos = np.array([r["pos_err_rms_km"] for r in runs])
    vel = np.array([r["vel_err_rms_mps"] for r in runs])
    n = ens["n_state"]
    nees = ens["nees"][:, 1:]                    # epoch 0 is the a-priori draw itself
    nees_mean, _, nees_frac = analysis.ensemble_fraction_inside(nees, n)
    nis_mean, _, nis_frac = analysis.ensemble_fraction_inside(ens["nis"], 1)
    return {
        "runs": runs,
        "n_runs": len(runs),
        "pos_err_rms_km_median": float(np.median(pos)),
        "pos_err_rms_km_max": float(np.max(pos)),
        "vel_err_rms_mps_median": float(np.median(vel)),
        "vel_err_rms_mps_max": float(np.max(vel)),
        "nees_dof": n,
        "nees_ensemble_mean": float(np.nanmean(nees_mean)),
        "nees_interval_95": list(analysis.chi2_interval(n, len(runs))),
        "nees_fraction_inside": float(nees_frac),
        "nis_ensemble_mean": float(np.nanmean(nis_mean)),
        "nis_interval_95": list(analysis.chi2_interval(1, len(runs))),
        "nis_fraction_inside": float(nis_frac),
        "innovation_by_pulsar": innovation_by_pulsar(ens),
        # every member shares the scenario, so the first member's block is the ensemble's
        "world": ens["summaries"][0].get("world") if ens["summaries"] else None,
    }


def innovation_by_pulsar(ens: dict) -> dict:
    """Per pulsar: count, mean and standard error (std / sqrt(n)) of the accepted dwells'
    normalised innovations y / sqrt(S) over all runs, and the mean in standard errors (a bias
    test: |z| <= 3)."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np

    out = {}
    for i, name in enumerate(ens.get("pulsars", ())):
        u = ens["innov"][ens["innov_pulsar"] == i]
        u = u[np.isfinite(u)]
        if u.size < 2:
            continue
        se = float(np.std(u, ddof=1) / np.sqrt(u.size))
        out[name] = {"n": int(u.size), "mean": float(np.mean(u)), "se": se,
                     "z": float(np.mean(u) / se) if se > 0 else 0.0}
    return out


def format_table(name: str, s: dict) -> str:
    world = (s.get("world") or {}).get("kind", "unstated")
    lines = [f"{name}: {s['n_runs']} runs, {world} world",
             "  seed  pos RMS km  pos max km  vel RMS mm/s  clock RMS us  NEES mean  NIS mean"
             "  accepted  rejected"]
    for r in s["runs"]:
        rej = sum(r["measurements_rejected"].values())
        lines.append(f"  {r['seed']:4d}  {r['pos_err_rms_km']:10.2f}  {r['pos_err_max_km']:10.1f}"
                     f"  {r['vel_err_rms_mps'] * 1e3:12.2f}  {r['clock_err_rms_us']:12.2f}"
                     f"  {r['nees_mean']:9.2f}  {r['nis_mean']:8.3f}  {r['measurements_accepted']:8d}"
                     f"  {rej:8d}")
    lo, hi = s["nees_interval_95"]
    nlo, nhi = s["nis_interval_95"]
    lines += [
        f"position RMS: median {s['pos_err_rms_km_median']:.2f} km, worst {s['pos_err_rms_km_max']:.2f} km;"
        f" velocity RMS: median {s['vel_err_rms_mps_median'] * 1e3:.2f} mm/s,"
        f" worst {s['vel_err_rms_mps_max'] * 1e3:.2f} mm/s",
        f"ensemble NEES ({s['nees_dof']} states): mean {s['nees_ensemble_mean']:.2f}, inside"
        f" [{lo:.2f}, {hi:.2f}] at {s['nees_fraction_inside']:.0%} of epochs",
        f"ensemble NIS: mean {s['nis_ensemble_mean']:.3f}, inside [{nlo:.3f}, {nhi:.3f}] at"
        f" {s['nis_fraction_inside']:.0%} of measurement epochs",
    ]
    lines += [f"  {name}: mean normalised innovation {b['mean']:+.3f} +- {b['se']:.3f}"
              f" ({b['z']:+.1f} standard errors, {b['n']} dwells)"
              for name, b in s.get("innovation_by_pulsar", {}).items()]
    return "\n".join(lines)


def ensemble_figure(path, ens: dict, s: dict, title: str):
    """Ensemble-mean NEES per cycle and NIS per measurement epoch against their 95% bands."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np
    from sim.analysis.plots import agg_pyplot

    # lazy: scipy.stats costs ~0.5 s and `xnav --help` imports every subcommand module
    from sim.analysis import consistency as analysis

    plt = agg_pyplot()
    days_per_cycle = ens["cycle_s"] / DAY_S
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    nees = ens["nees"][:, 1:]
    t = (np.arange(nees.shape[1]) + 1) * days_per_cycle
    a1.plot(t, np.nanmean(nees, axis=0), lw=0.8, color="C0", label="ensemble mean NEES")
    a1.axhspan(*s["nees_interval_95"], color="C2", alpha=0.25, label="95% interval")
    a1.set_ylabel(f"NEES ({s['nees_dof']} states)")
    a1.legend(loc="upper right", fontsize=8)
    a1.grid(alpha=0.3)
    tm = ens["meas_cycles"] * days_per_cycle
    nis_mean, _, _ = analysis.ensemble_fraction_inside(ens["nis"], 1)
    a2.plot(tm, nis_mean, ".", ms=3, color="C0", label="ensemble mean NIS")
    a2.axhspan(*s["nis_interval_95"], color="C2", alpha=0.25, label="95% interval")
    a2.set_ylabel("NIS")
    a2.set_xlabel("time since start [days]")
    a2.legend(loc="upper right", fontsize=8)
    a2.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run(args) -> int:
    # lazy: the scenario schema and the ensemble runner cost ~0.1 s; `xnav --help` imports this
    # module
    from sim.cli.checks import FlagError, out_dir_for
    from sim.loop.engines import EnsembleError
    from sim.loop.ensemble import aggregate, run_ensemble
    from sim.scenario import schema as scenario

    seeds = parse_seeds(args.seeds)
    if args.processes is not None and args.processes < 1:
        raise FlagError(f"--processes must be >= 1, got {args.processes}")
    if args.scheduler is not None and args.engine != "dask":
        raise FlagError(f"--scheduler {args.scheduler} needs --engine dask (not {args.engine})")
    scn = scenario.load(args.scenario) if args.scenario else scenario.load_default()
    if args.days is not None:
        scn = scn.replace(scenario={"days": args.days})
    out = out_dir_for(args, scn.name, "_ensemble")
    bar = None if args.quiet else ProgressBar(f"xnav ensemble {scn.name}", stream=sys.stderr)
    if bar is not None:
        show_cache_builds(sys.stderr)
    try:
        ens, failed = run_ensemble(scn, seeds, engine=args.engine, workers=args.processes,
                                   scheduler_address=args.scheduler,
                                   progress=None if bar is None else bar.update), {}
    except EnsembleError as exc:
        failed = exc.failed
        survivors = [r for r in exc.results if r is not None]
        ens = aggregate(scn, survivors) if survivors else None
    finally:
        if bar is not None:
            bar.close()
    for seed, why in sorted(failed.items()):
        print(f"xnav ensemble: member seed {seed} failed: {why.strip().splitlines()[-1]}",
              file=sys.stderr)
    if ens is None:
        print(f"xnav ensemble: error: all {len(seeds)} members failed; nothing written",
              file=sys.stderr)
        return 1
    _write_outputs(args, scn, out, ens, sorted(failed))
    if failed:
        print(f"xnav ensemble: error: {len(failed)} of {len(seeds)} members failed (seeds "
              f"{', '.join(map(str, sorted(failed)))}); the {len(seeds) - len(failed)} others "
              f"are in {out / 'ensemble.json'}", file=sys.stderr)
        return 1
    return 0


def _write_outputs(args, scn, out, ens: dict, failed_seeds: list) -> None:
    s = summarise(ens)
    s["scenario"] = scn.name
    s["days"] = scn.days
    if failed_seeds:
        s["failed_seeds"] = failed_seeds
    out.mkdir(parents=True, exist_ok=True)
    (out / "ensemble.json").write_text(json.dumps(s, indent=2) + "\n")
    ensemble_figure(out / "ensemble_nees_nis.png", ens, s,
                    f"{scn.name}: {s['n_runs']} runs, ensemble NEES and NIS")
    arrival = _arrival(out, ens, scn.name)
    if args.json:
        note = {} if "n_runs" in arrival else {"arrival_note": NO_ARRIVAL}
        print(json.dumps(dict(s, arrival=arrival, **note)))
    else:
        print(format_table(scn.name, s))
        print(_arrival_lines(arrival))
        print(f"outputs in {out}")


def _arrival(out, ens, name) -> dict:
    """Arrival and schedule aggregates (sim.analysis.arrival_ensemble), written next to ensemble.json."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    from sim.analysis.arrival_ensemble import write_arrival_outputs

    return write_arrival_outputs(out, ens, name)


def _arrival_lines(a: dict) -> str:
    lines = [f"position RMS: median {a['pos_err_rms_km_median']:.2f} km, "
             f"worst {a['pos_err_rms_km_worst']:.2f} km"]
    if "n_runs" in a:
        lines.append(f"delivery |B - aim|: median {a['delivery_error_norm_km_median']:.1f} km; "
                     f"normalised mean square {a['delivery_nd2_mean']} "
                     f"(95 % interval {a['delivery_nd2_95_interval']}); "
                     f"dv total 99 % {a['dv_total_mps_99pct']:.3f} m/s")
    else:
        lines.append(NO_ARRIVAL)
    return "\n".join(lines)


# why an ensemble has no arrival_ensemble.json
NO_ARRIVAL = ("arrival: none (no member has arrival products: they come with guidance, a "
              "scenario whose [guidance] aims at the Mars B-plane); arrival_ensemble.json not "
              "written")
