"""`xnav trade [SCENARIO] --key K --values V1,V2,...`: a sizing sweep by covariance analysis.

Each point is one `xnav covariance` of the scenario with the key(s) changed; the table and the
plot give the position 1-sigma (true, with the consider parameters; RMS after day 30 and at the
end) and, with TCMs, the B-plane 3-sigma semi-major axis at delivery, against the key. A second
key (`--key2`, `--values2`) gives one curve per value. Knee: the first value after which one
doubling of the key buys less than `--knee-gain` of the sigma (numeric keys). `--requirement-km`
draws the requirement and names the smallest value that meets it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HELP = "trade sweep of one or two keys (area, dwell, pulsars, cycle, clock_factor) by covariance"


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML file or packaged name (default: cruise_to_mars)")
    parser.add_argument("--key", required=True,
                        help="SECTION.KEY or area, dwell, pulsars, cycle, slew, clock_factor")
    parser.add_argument("--values", required=True,
                        help="comma-separated values; pulsar sets separated by ';' "
                             "(e.g. 'B1937+21,J0437-4715;B1937+21,B1821-24,J0437-4715')")
    parser.add_argument("--key2", default=None, help="a second key: one curve per value")
    parser.add_argument("--values2", default=None, help="values of --key2")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="a fixed change to the scenario (repeatable)")
    parser.add_argument("--days", type=float, default=None, help="override [scenario].days")
    parser.add_argument("--requirement-km", type=float, default=None,
                        help="position 1-sigma requirement (km): a line on the plot")
    parser.add_argument("--knee-gain", type=float, default=0.10,
                        help="knee: gain per doubling below this fraction (default 0.10)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default: out/<scenario name>_trade)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figure")
    parser.add_argument("--json", action="store_true", help="print the table as one JSON object")


# analyses per sweep: 1-2 s each with the start-up, so 200 is a few minutes
MAX_ANALYSES = 200


def check_sweep(args, n1: int, n2: int) -> None:
    """One line for a sweep too long or a knee / requirement that is not a number of its kind."""
    import math

    from sim.cli.checks import FlagError

    if n1 * n2 > MAX_ANALYSES:
        raise FlagError(f"--values x --values2: {n1} x {n2} = {n1 * n2} analyses, above the "
                        f"limit {MAX_ANALYSES} (about 1-2 s each)")
    if not (math.isfinite(args.knee_gain) and 0.0 < args.knee_gain < 1.0):
        raise FlagError(f"--knee-gain {args.knee_gain}: a fraction of the sigma in (0, 1)")
    if args.requirement_km is not None and not (math.isfinite(args.requirement_km)
                                                and args.requirement_km > 0):
        raise FlagError(f"--requirement-km {args.requirement_km}: a positive distance in km")


def parse_values(flag: str, key: str, text: str) -> list:
    from sim.cli.checks import FlagError
    from sim.cli.settings import parse_value, split_key

    section, name = split_key(flag, key)
    if (section, name) == ("schedule", "pulsars"):
        sets = [[p.strip() for p in s.split(",") if p.strip()] for s in text.split(";")]
        vals = [s for s in sets if s]
    else:
        vals = [parse_value(flag, v) for v in text.split(",") if v.strip()]
    if not vals:
        raise FlagError(f"{flag} {text!r}: no values")
    return vals


def knee(values, sigmas, gain: float):
    """The first value after which a doubling improves sigma by less than `gain` (or None)."""
    for i in range(len(values) - 1):
        v0, v1, s0, s1 = values[i], values[i + 1], sigmas[i], sigmas[i + 1]
        if not (isinstance(v0, (int, float)) and isinstance(v1, (int, float)) and v1 > v0 > 0):
            return None
        if (s0 - s1) / s0 / math.log2(v1 / v0) < gain:
            return v0
    return None


def _label(v) -> str:
    return "+".join(v) if isinstance(v, list) else f"{v:g}" if isinstance(v, float) else str(v)


def run(args) -> int:
    # lazy: the analysis (~1 s); `xnav --help` imports this module
    from sim.analysis import lincov_products as lp
    from sim.analysis.lincov import run_lincov
    from sim.analysis.lincov_inputs import build_inputs
    from sim.cli.covariance import load_scenario
    from sim.cli.settings import apply_one

    base = load_scenario(args)
    values = parse_values("--values", args.key, args.values)
    values2 = (parse_values("--values2", args.key2, args.values2) if args.key2 else [None])
    check_sweep(args, len(values), len(values2))
    rows = []
    for v2 in values2:
        for v in values:
            scn = apply_one(base, "--values", args.key, v)
            if v2 is not None:
                scn = apply_one(scn, "--values2", args.key2, v2)
            s = lp.summary(run_lincov(build_inputs(scn)))
            row = {args.key: v,
                   "pos_sigma_true_km_rms_after_day30": s["pos_sigma_true_km_rms_after_day30"],
                   "pos_sigma_true_km_final": s["pos_sigma_true_km_final"],
                   "pos_sigma_filter_km_rms_after_day30": s["pos_sigma_filter_km_rms_after_day30"],
                   "information_share": s["information_share"]}
            if v2 is not None:
                row[args.key2] = v2
            bp = s.get("bplane_delivery", {}).get("true", {})
            if "sigma3_major_km" in bp:
                row["bplane_3sigma_major_km"] = bp["sigma3_major_km"]
            rows.append(row)
            if not args.json:
                print(f"  {_label(v):>24s}" + (f"  {_label(v2):>12s}" if v2 is not None else "")
                      + f"  {row['pos_sigma_true_km_rms_after_day30']:8.2f} km RMS"
                      f"  {row['pos_sigma_true_km_final']:8.2f} km final")
    out = {"scenario": base.name, "key": args.key, "key2": args.key2, "rows": rows,
           "knee": {}, "meets_requirement": {}}
    for v2 in values2:
        sel = [r for r in rows if r.get(args.key2) == v2] if v2 is not None else rows
        sig = [r["pos_sigma_true_km_rms_after_day30"] for r in sel]
        tag = _label(v2) if v2 is not None else "all"
        out["knee"][tag] = knee(values, sig, args.knee_gain)
        if args.requirement_km is not None:
            ok = [r[args.key] for r in sel
                  if r["pos_sigma_true_km_rms_after_day30"] <= args.requirement_km]
            out["meets_requirement"][tag] = ok[0] if ok else None
    dest = Path(args.out) if args.out else Path("out") / f"{base.name}_trade"
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "trade.json").write_text(json.dumps(out, indent=2) + "\n")
    out["outputs"] = {"table": str(dest / "trade.json")}
    if not args.no_plots:
        out["outputs"]["plot"] = plot_trade(dest / "trade.png", out, values, values2, args)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"knee: {out['knee']}; meets the requirement from: {out['meets_requirement']}")
        print(f"written: {', '.join(out['outputs'].values())}")
    return 0


def plot_trade(path, out, values, values2, args) -> str:
    # lazy: matplotlib ~0.5 s, only for the figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    numeric = all(isinstance(v, (int, float)) for v in values)
    xs = values if numeric else list(range(len(values)))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    has_b = any("bplane_3sigma_major_km" in r for r in out["rows"])
    for v2 in values2:
        sel = [r for r in out["rows"] if r.get(args.key2) == v2] if v2 is not None else out["rows"]
        lab = "" if v2 is None else f"{args.key2} = {_label(v2)}: "
        ax.plot(xs, [r["pos_sigma_true_km_rms_after_day30"] for r in sel], "o-",
                label=f"{lab}position 1-sigma, RMS after day 30")
        ax.plot(xs, [r["pos_sigma_true_km_final"] for r in sel], "s--",
                label=f"{lab}position 1-sigma at the end")
        if has_b:
            ax.plot(xs, [r.get("bplane_3sigma_major_km", float("nan")) / 3.0 for r in sel], "^:",
                    label=f"{lab}B-plane 1-sigma (major axis) at delivery")
        k = out["knee"].get(_label(v2) if v2 is not None else "all")
        if k is not None and numeric:
            ax.axvline(k, color="grey", lw=0.8, ls=":")
            ax.annotate(f"knee {k:g}", (k, ax.get_ylim()[1] * 0.9), fontsize=8)
    if args.requirement_km is not None:
        ax.axhline(args.requirement_km, color="r", lw=1.0, label="requirement")
    if numeric and min(values) > 0 and max(values) / min(values) >= 4:
        ax.set_xscale("log", base=2)
        ax.set_xticks(values)
        ax.set_xticklabels([f"{v:g}" for v in values])
    if not numeric:
        ax.set_xticks(xs)
        ax.set_xticklabels([_label(v) for v in values], rotation=15, fontsize=7)
    from sim.cli.settings import ALIASES

    full = ALIASES.get(args.key, args.key)
    ax.set_xlabel(args.key if full == args.key else f"{args.key} ({full})")
    ax.set_ylabel("km (true error, consider parameters included)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"xnav trade {out['scenario']}: {args.key}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
