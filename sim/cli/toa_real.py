"""The real-data half of `xnav toa`: --events FILE --par FILE [--orbit] [--template] [--span S |
--photons-per-toa N | --target-sigma-us S] [--tim OUT] [--json]; and what `xnav phases` and
`xnav template` share with it (the options, the phases of the events with the par and orbit).
Heavy imports stay inside the functions (`xnav --help` stays fast)."""

from __future__ import annotations

import json
import math
import sys

from ephemeris.errors import InputError
from ephemeris.offline import configure_astropy
from ephemeris.par_keys import overridden_limits
from sim.cli.par import add_limit_argument, limit_overrides

MAX_TOA_SPANS = 10_000         # --span: TOAs per file (each one a fit over its photons)
MIN_PHOTONS_PER_TOA = 20       # --photons-per-toa: fewer and a TOA has no pulse to fit
REFINE_STEPS = 3               # --target-sigma-us: rescalings of the photons per TOA
REFINE_TOLERANCE = 0.1         # ... until the spans' median sigma is this close to the target


def add_real_data_arguments(parser) -> None:
    g = parser.add_argument_group("real event data (instead of simulated dwells)")
    g.add_argument("--events", metavar="FILE", help="OGIP event file (NICER, RXTE, XMM-Newton, "
                   "Fermi-LAT FT1)")
    g.add_argument("--par", metavar="FILE", help="timing model (.par) for --events")
    g.add_argument("--orbit", metavar="FILE", help="orbit file (Fermi FT2, NICER/RXTE orbit) "
                   "for TIMEREF LOCAL events")
    g.add_argument("--template", metavar="FILE", help="template: Gaussian (PINT/pygaussfit "
                   "format) or Fourier (PINT's LCEmpiricalFourier file, as `xnav template` "
                   "writes); default: a profile from the data itself")
    g.add_argument("--harmonics", type=int, default=8, help="at most this many harmonics of the "
                   "profile from the data (without --template): as many as the photons support "
                   "by the H-test's best m, since every harmonic of noise shrinks the stated "
                   "sigma; that profile is folded from the same photons it times")
    spans = g.add_mutually_exclusive_group()
    spans.add_argument("--span", type=float, metavar="SECONDS", help="one TOA per span of this "
                       "length (default: one TOA for the whole file)")
    spans.add_argument("--photons-per-toa", type=int, metavar="N", help="one TOA per N "
                       f"consecutive photons (N >= {MIN_PHOTONS_PER_TOA}; a remainder under N/2 "
                       "joins the last TOA)")
    spans.add_argument("--target-sigma-us", type=float, metavar="US", help="TOAs of about this "
                       "sigma: photons per TOA scaled as sigma ~ 1/sqrt(photons), from the "
                       "whole file's sigma, then from the spans' median sigma (up to "
                       f"{REFINE_STEPS} times)")
    g.add_argument("--tim", metavar="OUT", help="write the usable TOAs as a Tempo2 .tim file")
    g.add_argument("--weight-column", metavar="NAME", help="photon weight column (Fermi)")
    g.add_argument("--min-weight", type=float, default=0.0, help="drop photons below this weight")
    g.add_argument("--energy-kev", type=float, nargs=2, metavar=("LO", "HI"),
                   help="energy band cut [LO, HI) keV")
    g.add_argument("--pi-range", type=int, nargs=2, metavar=("LO", "HI"),
                   help="PI channel cut [LO, HI)")
    g.add_argument("--no-gti", action="store_true", help="keep photons outside the GTIs")
    add_limit_argument(g)


def phases_of(args, events):
    """`PhotonPhases` of `events` with --par and --orbit (refused for times not at the craft);
    a par whose pulsar is not the file's OBJECT is warned about by name on stderr."""
    from sim.cli.checks import FlagError
    from sim.formats.orbit import read_orbit
    from sim.ground.toa_pipeline import photon_phases

    if args.orbit and events.timeref != "LOCAL":
        # the orbit is the observer's position, used only for times at the spacecraft; for
        # barycentred or geocentric times it would be ignored without a word
        where = {"SOLARSYSTEM": "already barycentred",
                 "GEOCENTRIC": "at the geocentre"}.get(events.timeref, "not at the spacecraft")
        raise FlagError(f"--orbit {args.orbit}: the times of {args.events} are TIMEREF "
                        f"{events.timeref} ({where}), so an orbit file is not used; leave "
                        "--orbit out")
    orbit = read_orbit(args.orbit) if args.orbit else None
    phot = photon_phases(events, args.par, orbit)
    warn_other_pulsar(args.par, phot.model.par, events)
    return phot


def warn_no_tzr(command: str, par_path, par) -> None:
    """A par without TZRMJD is phased from its PEPOCH term alone (phase 0 at PEPOCH + PHOFF):
    PINT instead puts the reference at the first TOA, so absolute phases and TOAs differ from
    PINT's by a constant (the review saw up to 544 us). Say so, one line."""
    if "TZRMJD" not in par:
        print(f"xnav {command}: warning: {par_path} has no TZRMJD: phase zero is the model's "
              "PEPOCH term, not a TZR reference TOA (PINT puts its reference at the first TOA: "
              "absolute phases differ from PINT's by a constant)", file=sys.stderr)


def _bare_name(name: str) -> str:
    """J0218+4232 of 'PSR J0218+4232', 'PSRJ0218+4232', 'j0218+4232' (case and prefix apart)."""
    s = name.strip().upper().replace(" ", "").replace("_", "")
    return s[3:] if s.startswith("PSR") else s


def warn_other_pulsar(par_path, par, events) -> None:
    """A par of one pulsar against photons of another phases noise: say so, by name."""
    psr = str(par.get_str("PSR", "") or par.get_str("PSRJ", "") or par.get_str("PSRB", "")
              or "")
    obj = events.object_name
    if psr and obj and _bare_name(psr) != _bare_name(obj):
        print(f"xnav: warning: {par_path} is the timing model of PSR {psr} but {events.path} "
              f"has OBJECT {obj!r}", file=sys.stderr)


def add_product_arguments(parser, out_help: str) -> None:
    """What `xnav phases` and `xnav template` share: --events, --par, --orbit, --out (a file),
    --json, --par-limit."""
    parser.add_argument("--events", metavar="FILE", required=True,
                        help="OGIP event file (NICER, RXTE, XMM-Newton, Fermi-LAT FT1)")
    parser.add_argument("--par", metavar="FILE", required=True, help="timing model (.par)")
    parser.add_argument("--orbit", metavar="FILE", help="orbit file (Fermi FT2, NICER/RXTE "
                        "orbit) for TIMEREF LOCAL events")
    parser.add_argument("--out", metavar="FILE", required=True, help=out_help)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_limit_argument(parser)
    parser.set_defaults(out_is_file=True)      # sim.cli.checks: --out is a file, not a folder


def with_par_limits(args, work) -> int:
    """`work(args)` with the --par-limit overrides in force."""
    with overridden_limits(limit_overrides(args.par_limit)):
        return work(args)


def run_real_data(args) -> int:
    return with_par_limits(args, _run_real_data)


def _run_real_data(args) -> int:
    configure_astropy()
    # lazy: the readers and the TOA pipeline cost ~0.8 s (astropy.io.fits, scipy.interpolate)
    # and `xnav --help` imports this module
    from sim.formats.ogip_events import read_events
    from sim.formats.templates import profile_from_phases, read_template
    from sim.formats.tim import write_tim
    from sim.cli.checks import FlagError
    from sim.ground.toa_pipeline import estimate_toas

    if not args.par:
        raise FlagError("--events needs --par FILE (the timing model)")
    if args.span is not None and not (args.span > 0 and math.isfinite(args.span)):
        raise FlagError(f"--span must be a positive number of seconds, got {args.span}")
    events = read_events(args.events, energy_range_kev=args.energy_kev, pi_range=args.pi_range,
                         weight_column=args.weight_column, min_weight=args.min_weight,
                         apply_gti=not args.no_gti)
    if len(events) == 0:
        raise InputError(f"{args.events}: no photons left after the GTI/band/weight cuts")
    if args.span is not None:
        t_s = events.times.to_seconds()          # float seconds: ample for a count of spans
        n_spans = float(t_s.max() - t_s.min()) / args.span
        if n_spans > MAX_TOA_SPANS:
            raise FlagError(f"--span {args.span:g}: {n_spans:.3g} spans over the "
                            f"{args.events} photons, above the limit {MAX_TOA_SPANS}")
    phot = phases_of(args, events)
    warn_no_tzr("toa", args.par, phot.model.par)
    if args.template:
        template = read_template(args.template)
    else:
        template = profile_from_phases(phot.phase_frac, events.weights, args.harmonics,
                                       source=f"{args.events} (folded)")
    photons_per_toa = _photons_per_toa(args, phot, template)
    toas = estimate_toas(phot, template, span_s=args.span, photons_per_span=photons_per_toa)
    n_tim = write_tim(args.tim, toas, telescope=events.telescope,
                      instrument=events.instrument) if args.tim else None
    summary = {
        "events_file": args.events, "par": args.par, "orbit": args.orbit,
        "telescope": events.telescope, "timesys": events.timesys, "timeref": events.timeref,
        "n_rows": events.n_rows, "n_photons": len(events),
        "n_outside_gti": events.n_outside_gti, "n_outside_band": events.n_outside_band,
        "n_below_weight": events.n_below_weight, "weighted": events.weights is not None,
        "template": template.describe(), "span_s": args.span,
        "template_from_same_photons": (not args.template
                                       or _same_file(template.describe().get("events_file"),
                                                     args.events)),
        "photons_per_toa": photons_per_toa, "target_sigma_us": args.target_sigma_us,
        "tim": args.tim,
        "n_tim_toas": n_tim,
        "toas": [{k: v for k, v in rec.items() if k != "toa"} for rec in toas],
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{events.telescope} {events.timesys}/{events.timeref}: {len(events)} photons "
          f"of {events.n_rows} ({args.events})")
    if not args.template:
        d = template.describe()
        print(f"  template: {d['n_harmonics']} harmonics (the H-test's best m, "
              f"{d['n_harmonics_asked']} allowed) folded from these same photons (no --template):"
              " the TOAs are not independent of it, and a TOA of the whole file has an offset "
              "of 0 by construction; give --template FILE (e.g. from `xnav template` on other "
              "data) for TOAs against an independent profile")
    elif _same_file(template.describe().get("events_file"), args.events):
        print(f"  template: {args.template} was folded from these same photons ({args.events}):"
              " the TOAs are not independent of it, and a TOA of the whole file has an offset "
              "of 0 by construction")
    if photons_per_toa is not None:
        print(f"  {photons_per_toa} photons per TOA"
              + (f" (for a sigma of {args.target_sigma_us:g} us)" if args.target_sigma_us
                 else ""))
    for i, rec in enumerate(toas):
        print(_span_line(i, rec))
    if args.tim:
        print(f"  wrote {n_tim} TOAs to {args.tim}")
    return 0


def _span_line(i: int, rec: dict) -> str:
    line = f"  span {i}: {rec['n_events']} photons, H = {rec['h_test']:.1f}, {rec['status']}"
    if "toa_mjd_tdb" in rec:
        m = rec["mismatch"]
        line += (f", TOA {rec['toa_mjd_tdb']} TDB +- {rec['sigma_us']:.2f} us, template "
                 f"chi2 {m['chi2']:.1f}/{m['dof']} (p = {m['p_value']:.2g})")
    if rec["status"] != "ok":
        line += f"; not used: {rec['reason']}"
    return line


def _photons_per_toa(args, phot, template) -> int | None:
    """--photons-per-toa as given, or the count for --target-sigma-us; each bounded by name."""
    from sim.cli.checks import FlagError

    n = len(phot.phase_frac)
    if args.photons_per_toa is not None:
        if args.photons_per_toa < MIN_PHOTONS_PER_TOA:
            raise FlagError(f"--photons-per-toa {args.photons_per_toa}: below "
                            f"{MIN_PHOTONS_PER_TOA} photons a TOA has no pulse to fit")
        per = args.photons_per_toa
    else:
        per = _photons_for_target(args, phot, template)
    if per is not None and n / per > MAX_TOA_SPANS:
        raise FlagError(f"{per} photons per TOA: {n / per:.3g} TOAs from the {n} photons, "
                        f"above the limit {MAX_TOA_SPANS}")
    return per


def _photons_for_target(args, phot, template) -> int | None:
    from sim.cli.checks import FlagError
    from sim.ground.toa_pipeline import estimate_toas, photons_for_sigma

    n = len(phot.phase_frac)
    target = args.target_sigma_us
    if target is None:
        return None
    if not (math.isfinite(target) and target > 0):
        raise FlagError(f"--target-sigma-us must be a positive number of microseconds, got "
                        f"{target}")
    whole = estimate_toas(phot, template)[0]
    if whole["status"] != "ok":
        raise FlagError(f"--target-sigma-us {target:g}: the whole file gives no TOA "
                        f"({whole['reason']}), so no span of it reaches a sigma")
    if target < whole["sigma_us"]:
        raise FlagError(f"--target-sigma-us {target:g}: the whole file ({n} photons) gives "
                        f"{whole['sigma_us']:.3g} us at best")
    # sigma ~ 1/sqrt(photons) at a fixed profile, but the whole file's own sigma is no fixed
    # point: a par that drifts over years smears the whole-file profile (Fermi J0030: 6.7 us
    # from 6973 photons, where spans of 436 give 6 us). So rescale from the spans' own median
    # sigma, a few times, until it is within REFINE_TOLERANCE of the target.
    per = photons_for_sigma(n, whole["sigma_us"], target)
    for _ in range(REFINE_STEPS):
        if per >= n or per < MIN_PHOTONS_PER_TOA:
            break
        sig = [r["sigma_us"] for r in estimate_toas(phot, template, photons_per_span=per)
               if r["status"] == "ok"]
        if not sig:
            break
        median = float(sorted(sig)[len(sig) // 2])
        if abs(median / target - 1.0) < REFINE_TOLERANCE:
            break
        per = photons_for_sigma(per, median, target)
    if per < MIN_PHOTONS_PER_TOA:
        raise FlagError(f"--target-sigma-us {target:g}: {per} photons per TOA, below "
                        f"{MIN_PHOTONS_PER_TOA} (a TOA per handful of photons); ask a smaller "
                        "sigma")
    return min(per, n)


def _same_file(a, b) -> bool:
    from pathlib import Path

    return bool(a) and Path(a).resolve() == Path(b).resolve()
