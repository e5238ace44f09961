"""`xnav par`: what this project makes of a .par file, and the ground-side TZR conversion.

    xnav par check FILE [--against-pint] [--json] [--par-limit NAME=LOW:HIGH ...]
    xnav par convert FILE --out OUT [--par-limit NAME=LOW:HIGH ...]

`check` lists every key as modelled, catalogue, ignored (irrelevant at infinite frequency) or
refused, says whether the file loads as a timing model, and with --against-pint gives the
largest SSB phase difference from PINT over the file's span (and the astrometric delay
difference at the geocentre). `convert` writes the file with its TZR reference converted by
PINT to an SSB infinite-frequency reference, which the flight-side model reads, in a form PINT
reads too (no comment after a value). `--par-limit` moves one plausibility limit of the reader by
name (`ephemeris.par_keys.LIMITS`) for a file whose values are real but beyond the population
the limits were set from.
"""

from __future__ import annotations

import json
import re
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

HELP = "check a .par file (modelled / ignored / refused keys, vs PINT) or convert its TZR"


def add_limit_argument(parser) -> None:
    parser.add_argument("--par-limit", action="append", default=[], metavar="NAME=LOW:HIGH",
                        help="move one .par plausibility limit (F0, F1, PB, A1, MJD, WAVE, ...; "
                             "either end may be left empty to keep it), e.g. F1=-1e-6:1e-6")


def limit_overrides(texts) -> dict:
    """{name: (low, high)} from --par-limit NAME=LOW:HIGH values; FlagError naming a bad one."""
    # lazy: as in _load, `xnav --help` imports this module
    from ephemeris.par_keys import LIMITS
    from sim.cli.checks import FlagError

    out = {}
    for text in texts or ():
        name, eq, bounds = text.partition("=")
        name = name.strip().upper()
        low, colon, high = bounds.partition(":")
        if not eq or not colon or name not in LIMITS:
            raise FlagError(f"--par-limit {text}: give NAME=LOW:HIGH with NAME one of "
                            f"{', '.join(sorted(LIMITS))}")
        try:
            pair = tuple(float(v) if v.strip() else None for v in (low, high))
        except ValueError:
            raise FlagError(f"--par-limit {text}: LOW and HIGH must be numbers") from None
        if any(v is not None and v != v for v in pair) or (None not in pair and pair[0] > pair[1]):
            raise FlagError(f"--par-limit {text}: LOW must not be above HIGH (and no NaN)")
        out[name] = pair
    return out


def add_arguments(parser) -> None:
    sub = parser.add_subparsers(dest="par_command", metavar="ACTION", required=True)
    check = sub.add_parser(
        "check", help="classify every key and try to load the model",
        description="Classify every key of a .par file and try to load it as a timing model.",
        epilog="Exit status: 0 the file loads; 1 the check ran and refuses the file (the report "
               "on stdout, one line 'refused' naming the file and the field on stderr); 2 the "
               "check could not run (no such file, not a regular file, a bad flag: one line "
               "on stderr).")
    check.add_argument("file", help=".par file")
    check.add_argument("--against-pint", action="store_true",
                       help="also compare the SSB phase with PINT over the file's span")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    add_limit_argument(check)
    conv = sub.add_parser("convert", help="convert the TZR reference to the SSB (uses PINT)")
    conv.add_argument("file", help=".par file")
    conv.add_argument("--out", required=True, help="where to write the converted .par file")
    add_limit_argument(conv)


def _load(path) -> dict:
    # lazy (here and below): the .par modules cost ~50 ms and `xnav --help` imports this module
    from ephemeris.par_astrometry import equatorial_astrometry, inverse_distance_per_m
    from ephemeris.parfile import ParFile, ParFileError
    from ephemeris.timing_model import TimingModel
    from sim.ground.par_pint import needs_ground_conversion

    try:
        par = ParFile.read(path)
        equatorial_astrometry(par)
        inverse_distance_per_m(par)
        model = TimingModel(par)
    except ParFileError as exc:
        status = "needs_ground_tzr_conversion" if needs_ground_conversion(exc) else "refused"
        return {"status": status, "error": str(exc), "key": exc.key, "line": exc.line}
    return {"status": "loads", "model": repr(model), "absolute_phase": model.has_absolute_phase,
            "binary": model.binary.name if model.binary else None,
            "spin_terms": model.n_spin, "glitches": len(model.glitches.epochs)
            if model.glitches else 0, "wave_terms": len(model.waves.amplitudes)
            if model.waves else 0}


def check(path, against_pint: bool) -> dict:
    from ephemeris.par_keys import ParFileError, survey
    from ephemeris.text_files import read_utf8_text

    text = read_utf8_text(Path(path), lambda why: ParFileError(str(path), None, None, why))
    rows = survey(text)
    result = {"file": str(path),
              "modelled": sorted({k for _, k, c, _ in rows if c == "modelled"}),
              "catalogue": sorted({k for _, k, c, _ in rows if c == "catalogue"}),
              "ignored": sorted({k for _, k, c, _ in rows if c == "irrelevant"}),
              "refused": [{"line": ln, "key": k, "reason": why}
                          for ln, k, c, why in rows if c == "refused"]}
    result.update(_load(path))
    if against_pint and result["status"] != "refused":
        from sim.ground import par_pint

        phase = par_pint.compare_ssb_phase(path)
        astro = par_pint.compare_astrometry(path)
        result["against_pint"] = {**phase, "max_astrometry_delay_error_ns":
                                  astro["max_delay_error_ns"]}
    return result


def _families(keys) -> str:
    """Numbered keys grouped: DMX_0001 .. DMX_0114 -> 'DMX_* (114)'."""
    fam = Counter(re.sub(r"_\d+$", "_*", k) for k in keys)
    return " ".join(k if n == 1 else f"{k} ({n})" for k, n in fam.items()) or "-"


def _print(res: dict) -> None:
    print(f"{res['file']}: {res['status']}" + (f" - {res['error']}" if "error" in res else
                                               f" - {res['model']}"))
    print(f"  modelled:  {_families(res['modelled'])}")
    if res["catalogue"]:
        print(f"  catalogue: {' '.join(res['catalogue'])}")
    print(f"  ignored (no effect at infinite frequency): {_families(res['ignored'])}")
    for r in res["refused"]:
        key = r["key"] if len(r["key"]) <= 40 else r["key"][:40] + f"... ({len(r['key'])} chars)"
        print(f"  REFUSED line {r['line']}: {key}: {r['reason'][:400]}")
    if "against_pint" in res:
        p = res["against_pint"]
        how = ""
        if p["absolute_phase"]:
            how = (" (absolute phase, TZR converted on the ground)"
                   if p["tzr_converted_on_ground"] else " (absolute phase)")
        print(f"  vs PINT over MJD {p['span_mjd'][0]:.0f}-{p['span_mjd'][1]:.0f}: max SSB phase "
              f"difference {p['max_phase_error_ns']:.3g} ns{how}; astrometric delay "
              f"{p['max_astrometry_delay_error_ns']:.2g} ns")


def run(args) -> int:
    from ephemeris.par_keys import overridden_limits  # lazy: as in _load

    with overridden_limits(limit_overrides(args.par_limit)):
        return _run(args)


def _run(args) -> int:
    if args.par_command == "convert":
        from ephemeris.errors import InputError
        from ephemeris.parfile import ParFile
        from ephemeris.timing_model import TimingModel
        from sim.ground.par_pint import convert_tzr

        par = ParFile.read(args.file)
        if "TZRMJD" not in par:
            raise InputError(f"{args.file}: no TZRMJD: nothing to convert")
        out = convert_tzr(par)
        TimingModel(out)                     # the converted file must load on the flight side
        # the conversion's provenance as a header line, and no comment after a value anywhere:
        # PINT refuses `TZRMJD ... # comment`, and the output is for PINT as much as for us
        out.header = out.header + (f"TZRMJD: {out.entry('TZRMJD').comment}",)
        out.entries["TZRMJD"] = replace(out.entry("TZRMJD"), comment="")
        out.write(args.out, pint_readable=True)
        print(f"wrote {args.out}: TZRMJD {out['TZRMJD']} TZRSITE @ TZRFRQ inf "
              f"(from site {par['TZRSITE']})")
        return 0
    res = check(args.file, args.against_pint)
    if args.json:
        print(json.dumps(res))
    else:
        _print(res)
    if res["status"] == "refused":      # the verdict, on stderr too: not only in the report
        print(f"xnav par check: refused: {res.get('error', res['file'])}", file=sys.stderr)
        return 1
    return 0
