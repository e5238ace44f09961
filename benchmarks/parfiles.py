"""Benchmark: real and probe .par files through our reader and timing model, against PINT.

Corpus: every .par file in PINT's package data (`pint/data/examples`, found in the installed
`pint-pulsar`), plus this repository's probes (`tests/data/par_probes`, one file per feature,
each built so that ignoring its feature would move the phase by >= 1 us). For each file:

- ours: `ephemeris.parfile.ParFile` + `ephemeris.timing_model.TimingModel`; a TZR reference at
  an observatory / the geocentre / a dispersed radio frequency is first converted on the ground
  (`sim.ground.par_pint.convert_tzr`, which asks PINT), as the flight upload would be;
- SSB phase vs PINT (`get_model`, barycentric TDB TOAs, absolute phase where the file has a
  TZR reference) at 200 epochs over the file's span, error in ns of time;
- astrometry vs PINT: our flight SSB delay (`flightnav.barycentre.ssb_delay_s`, direction with
  proper motion, distance from PX) for geocentric TOAs against PINT's geometric + solar
  Shapiro delay;
- probes only: the feature's effect, by PINT alone (the probe with and without its '# feature'
  lines), which must be >= 1 us for the probe to count.

Status: agree (both errors <= 1 ns), refused (ParFileError naming a key; for a probe, the key
it expects), silently_wrong (loaded, error > 1 ns), unverified (loaded but PINT could not
evaluate it), probe_failed (a probe that did not do what its header says, or too weak).
For each refused file, whether PINT reads it (`pint_reads`; `refused_but_pint_reads` counts
them, with what PINT does with the refused key: PINT drops a key it does not know with a
warning, which this reader refuses rather than drop silently).

    python benchmarks/parfiles.py [--json] [--n-epochs N] [--no-effects]
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ephemeris.par_astrometry import equatorial_astrometry, inverse_distance_per_m  # noqa: E402
from ephemeris.parfile import ParFile, ParFileError  # noqa: E402
from ephemeris.timing_model import TimingModel  # noqa: E402
from sim.ground import par_pint  # noqa: E402
from sim.ground.par_pint import needs_ground_conversion  # noqa: E402

PROBE_DIR = ROOT / "tests" / "data" / "par_probes"
LIMIT_NS = 1.0
MIN_EFFECT_NS = 1000.0


def corpus_files() -> list[Path]:
    import pint  # lazy: PINT is set up offline first (main); only its example files are read

    examples = Path(pint.__file__).parent / "data" / "examples"
    return sorted(Path(p) for p in glob.glob(str(examples / "*.par*")))


def probe_files() -> list[Path]:
    return sorted(PROBE_DIR.glob("*.par"))


def expectation(path: Path):
    """A probe's header: ('agree', None) or ('refused', KEY); corpus files: (None, None)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("# expect-refused:"):
            return "refused", line.split(":", 1)[1].strip()
        if line.startswith("# expect: agree"):
            return "agree", None
    return None, None


def our_refusal(path: Path):
    """The ParFileError our reader/model raises for this file (None if it loads, possibly after
    the ground-side TZR conversion)."""
    try:
        par = ParFile.read(path)
        equatorial_astrometry(par)
        inverse_distance_per_m(par)
        TimingModel(par)
    except ParFileError as exc:
        return None if needs_ground_conversion(exc) else exc
    return None


def pint_reads(path: Path) -> bool:
    """Whether PINT builds a timing model from the file (its warnings aside)."""
    try:
        par_pint.pint_model(path.read_text(encoding="utf-8"), str(path))
    except Exception:  # PINT's refusal: its own error classes, ValueError, ...
        return False
    return True


def evaluate_file(path: Path, n_epochs: int = 200, effects: bool = True) -> dict:
    expect, expect_key = expectation(path)
    rec = {"file": path.name, "kind": "probe" if expect else "corpus"}
    refusal = our_refusal(path)
    if refusal is not None:
        rec.update(status="refused", key=refusal.key, message=str(refusal),
                   pint_reads=pint_reads(path))
        if expect == "agree" or (expect == "refused" and refusal.key != expect_key):
            rec["status"] = "probe_failed"
        return rec
    try:
        phase = par_pint.compare_ssb_phase(path, n=n_epochs)
        astro = par_pint.compare_astrometry(path, n=max(10, n_epochs // 4))
    except Exception as exc:  # PINT could not build or evaluate the model
        rec.update(status="unverified" if expect is None else "probe_failed",
                   message=f"PINT: {type(exc).__name__}: {exc}"[:300])
        return rec
    rec.update(max_phase_error_ns=phase["max_phase_error_ns"],
               max_astrometry_error_ns=astro["max_delay_error_ns"],
               absolute_phase=phase["absolute_phase"],
               tzr_converted_on_ground=phase["tzr_converted_on_ground"],
               span_mjd=phase["span_mjd"])
    worst = max(phase["max_phase_error_ns"], astro["max_delay_error_ns"])
    rec["status"] = "agree" if worst <= LIMIT_NS else "silently_wrong"
    if expect == "refused":
        rec["status"] = "probe_failed"
        rec["message"] = f"expected a refusal naming {expect_key}, but the file loaded"
    elif expect == "agree" and effects:
        rec["feature_effect_ns"] = par_pint.feature_effect_ns(path, n=n_epochs)
        if rec["feature_effect_ns"] < MIN_EFFECT_NS and rec["status"] == "agree":
            rec["status"] = "probe_failed"
            rec["message"] = "probe too weak: its feature moves the phase by less than 1 us"
    return rec


def summarise(records: list[dict]) -> dict:
    def count(status):
        return sum(r["status"] == status for r in records)
    agreeing = [r for r in records if r["status"] == "agree"]
    effects = [r["feature_effect_ns"] for r in records if "feature_effect_ns" in r]
    return {
        "files": len(records),
        "agree": count("agree"),
        "refused": count("refused"),
        "silently_wrong": count("silently_wrong"),
        "refused_but_pint_reads": sum(r["status"] == "refused" and r["pint_reads"]
                                      for r in records),
        "refused_but_pint_reads_files": [f"{r['file']} ({r['key']})" for r in records
                                         if r["status"] == "refused" and r["pint_reads"]],
        "max_phase_error_ns": max((r["max_phase_error_ns"] for r in agreeing), default=None),
        "max_astrometry_error_ns": max((r["max_astrometry_error_ns"] for r in agreeing),
                                       default=None),
        "unverified": count("unverified"),
        "probe_failed": count("probe_failed"),
        "corpus_files": sum(r["kind"] == "corpus" for r in records),
        "probe_files": sum(r["kind"] == "probe" for r in records),
        "min_probe_feature_effect_ns": min(effects) if effects else None,
        "per_file": records,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--n-epochs", type=int, default=200)
    parser.add_argument("--no-effects", action="store_true",
                        help="skip the probes' feature-effect runs (half the time)")
    args = parser.parse_args(argv)
    par_pint.setup_pint_offline()
    t0 = time.perf_counter()
    records = [evaluate_file(p, args.n_epochs, not args.no_effects)
               for p in corpus_files() + probe_files()]
    result = summarise(records)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    if args.json:
        print(json.dumps(result))
        return 0
    for r in records:
        err = (f"phase {r['max_phase_error_ns']:.3g} ns, astrometry "
               f"{r['max_astrometry_error_ns']:.2g} ns" if "max_phase_error_ns" in r
               else r.get("message", ""))
        eff = f", feature moves {r['feature_effect_ns'] / 1e3:.3g} us" \
            if "feature_effect_ns" in r else ""
        print(f"  {r['status']:<14} {r['kind']:<6} {r['file']:<38} {err}{eff}")
    print({k: v for k, v in result.items() if k != "per_file"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
