"""`xnav phases`: each photon's pulse phase, added to a copy of the event file as PINT's
`photonphase --outfile` writes it (column PULSE_PHASE; ABS_PHASE with --absphase).

Every row of the events table is phased (PINT's photonphase applies no GTI or band cut either);
the phases are the par's absolute phases (from its TZR reference, as PINT's with abs_phase); a par
without TZRMJD is refused by name, as PINT's photonphase refuses it.
"""

from __future__ import annotations

import json

from ephemeris.errors import InputError
from ephemeris.offline import configure_astropy
from sim.cli.toa_real import add_product_arguments, phases_of, with_par_limits

HELP = ("photon pulse phases of a real event file: a copy of it with a PULSE_PHASE column, "
        "as PINT's photonphase writes")


def add_arguments(parser) -> None:
    add_product_arguments(parser, "the event file copy to write, with PULSE_PHASE")
    parser.add_argument("--absphase", action="store_true", help="also the integer cycle, "
                        "column ABS_PHASE (PINT's photonphase --absphase)")


def run(args) -> int:
    return with_par_limits(args, _run)


def _run(args) -> int:
    configure_astropy()
    # lazy: the readers and the barycentring cost ~0.8 s; `xnav --help` imports this module
    import numpy as np

    from sim.formats.ogip_events import read_events
    from sim.formats.phase_column import write_phase_columns
    from sim.ground.weighted_toa import weighted_h_test

    def h_test(phases):          # every photon weight 1: de Jager's H-test
        return weighted_h_test(phases, np.ones_like(phases))

    events = read_events(args.events, apply_gti=False)
    if len(events) == 0:
        raise InputError(f"{args.events}: no photons in the events table")
    phot = phases_of(args, events)
    if not phot.model.has_absolute_phase:
        # without a TZR reference TOA the phase counts from PEPOCH: not the absolute phase
        # these columns hold (PINT's photonphase refuses such a model too)
        raise InputError(f"{args.par}: no TZRMJD (the absolute phase's reference TOA): "
                         "PULSE_PHASE would count from PEPOCH, not from the pulsar's own zero "
                         "(PINT's photonphase refuses such a par too); add the TZR* lines")
    n = write_phase_columns(args.events, args.out, events.rows, phot.phase_frac,
                            phot.phase_int if args.absphase else None)
    frac = np.mod(phot.phase_frac, 1.0)
    summary = {"events_file": args.events, "par": args.par, "orbit": args.orbit,
               "out": args.out, "n_rows": events.n_rows, "n_phased": n,
               "columns": ["PULSE_PHASE"] + (["ABS_PHASE"] if args.absphase else []),
               "h_test": h_test(frac)}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{events.telescope} {events.timesys}/{events.timeref}: {n} of {events.n_rows} rows "
          f"phased with {args.par}; H-test {summary['h_test']:.1f} (unweighted)")
    print(f"  wrote {args.out} ({', '.join(summary['columns'])})")
    return 0

