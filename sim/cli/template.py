"""`xnav template`: a pulse template from a real event file, for `xnav toa --template` and for
PINT's template tools.

The template is the Fourier series of the folded photons (`sim.formats.templates.
profile_from_phases`: trigonometric moments, weighted by the photon weights if given, with
their standard errors, Hann-tapered). The harmonic cut is the data's: the H-test's best m (de
Jager et al. 1989), at most --harmonics. The file is PINT's LCEmpiricalFourier format
(`pint.templates.lcprimitives.LCEmpiricalFourier(input_file=...)`), uncertainties in comments.
"""

from __future__ import annotations

import json
import sys

from ephemeris.errors import InputError
from ephemeris.offline import configure_astropy
from sim.cli.toa_real import (MIN_PHOTONS_PER_TOA, add_product_arguments, phases_of,
                              warn_no_tzr, with_par_limits)

HELP = ("a Fourier pulse template from a real event file (harmonics by the H-test), as PINT's "
        "LCEmpiricalFourier file, for `xnav toa --template`")
NO_PULSE_FALSE_ALARM = 1e-3   # the H-test false alarm above which no pulse is detected
PEAK_GRID = 4096          # phases searched for the template's peak


def add_arguments(parser) -> None:
    add_product_arguments(parser, "template file to write")
    parser.add_argument("--harmonics", type=int, default=20, help="at most this many harmonics "
                        "(the data choose fewer by the H-test's best m)")
    parser.add_argument("--weight-column", metavar="NAME", help="photon weight column (Fermi)")
    parser.add_argument("--min-weight", type=float, default=0.0,
                        help="drop photons below this weight")
    parser.add_argument("--energy-kev", type=float, nargs=2, metavar=("LO", "HI"),
                        help="energy band cut [LO, HI) keV")
    parser.add_argument("--pi-range", type=int, nargs=2, metavar=("LO", "HI"),
                        help="PI channel cut [LO, HI)")
    parser.add_argument("--no-gti", action="store_true", help="keep photons outside the GTIs")


def run(args) -> int:
    return with_par_limits(args, _run)


def _run(args) -> int:
    configure_astropy()
    # lazy: the readers and the barycentring cost ~0.8 s; `xnav --help` imports this module
    import numpy as np

    from sim.formats.ogip_events import read_events
    from sim.formats.templates import profile_from_phases, write_fourier_template

    events = read_events(args.events, energy_range_kev=args.energy_kev, pi_range=args.pi_range,
                         weight_column=args.weight_column, min_weight=args.min_weight,
                         apply_gti=not args.no_gti)
    if len(events) == 0:
        raise InputError(f"{args.events}: no photons left after the GTI/band/weight cuts")
    if len(events) < MIN_PHOTONS_PER_TOA:
        # a profile of a handful of photons has no standard error (one photon: sigma 0, S/N inf)
        raise InputError(f"{args.events}: {len(events)} photons after the GTI/band/weight cuts: "
                         f"a template needs at least {MIN_PHOTONS_PER_TOA} (as a TOA does)")
    phot = phases_of(args, events)
    warn_no_tzr("template", args.par, phot.model.par)
    tpl = profile_from_phases(phot.phase_frac, events.weights, args.harmonics,
                              source=args.events)
    grid = np.arange(PEAK_GRID) / PEAK_GRID
    dens = tpl.density(grid)
    peak = float(grid[int(np.argmax(dens))])
    d = tpl.describe()
    snr = np.abs(tpl.coeffs) / np.abs(tpl.sigma_coeffs)
    write_fourier_template(args.out, tpl, comments=(
        f"xnav template: {d['n_harmonics']} harmonics of {args.events} "
        f"({len(events)} photons{', weighted by ' + args.weight_column if events.weights is not None else ''}) "
        f"phased with {args.par}",
        f"harmonic cut: {d['harmonic_rule']} {d['n_harmonics_asked']} (H = {d['h_test']:.1f});"
        " Hann-tapered",
        "density 1 + 2 sum_k (alpha_k cos 2 pi k phase + beta_k sin 2 pi k phase); after each "
        "line its standard errors"), events_file=args.events)
    # a template of photons without a detected pulse is a profile of noise: `xnav toa` would
    # then fit the real pulse to it and call the TOA ok; say so (the flight's 1e-3 limit)
    from flightnav.toa import h_test_false_alarm

    false_alarm = h_test_false_alarm(d["h_test"])
    if false_alarm > NO_PULSE_FALSE_ALARM:
        print(f"xnav template: warning: no pulse detected in {args.events} with {args.par}: "
              f"H = {d['h_test']:.1f}, false-alarm probability {false_alarm:.2g} > "
              f"{NO_PULSE_FALSE_ALARM:g}: {args.out} is a profile of noise", file=sys.stderr)
    summary = {"events_file": args.events, "par": args.par, "out": args.out,
               "false_alarm": false_alarm,
               "n_photons": len(events), "weighted": events.weights is not None,
               "n_harmonics": d["n_harmonics"], "n_harmonics_asked": d["n_harmonics_asked"],
               "harmonic_rule": d["harmonic_rule"], "h_test": d["h_test"],
               "peak_phase": peak, "floor_lifted": tpl.floor_lifted,
               "harmonic_snr": [float(x) for x in snr]}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{events.telescope} {events.timesys}/{events.timeref}: {len(events)} photons; "
          f"template of {d['n_harmonics']} harmonics ({d['harmonic_rule']} "
          f"{d['n_harmonics_asked']}; H = {d['h_test']:.1f}), peak at phase {peak:.4f}")
    print("  |c_k| / sigma: " + " ".join(f"{x:.1f}" for x in snr))
    print(f"  wrote {args.out} (PINT LCEmpiricalFourier format; for xnav toa --template)")
    return 0
