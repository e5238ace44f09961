"""Par files, in process: mutated .par texts through `ParFile.parse` + `TimingModel` + `phase`.

Bases: the catalogue's ten files, the feature probes that PINT agrees with
(`tests/data/par_probes`, `# expect: agree`) and the real-data par files, as far as our reader
takes them unmutated. Oracles, for every accepted file:
- finite: the phase at three mission epochs is finite, its cycle count below 2^62 (a pulse
  phase is a finite number; an int64 cycle count that overflowed is wrong);
- invariant, comment: the same text with a comment line and trailing blanks added gives the
  same phase, bit for bit (comments and blanks carry no value);
- invariant, F0: F0 edited by a relative 1e-9 moves the phase by dF0 * (t - PEPOCH) to 1 %
  (d phase / d F0 = the emission time since PEPOCH; a binary delay of even 1e3 lt-s changes that
  by 1e-4 at the epochs' >= 1e7 s from PEPOCH), where that move is above 1e-3 cycles and the
  file's own F0 and PEPOCH lines read as plain numbers; a refusal of the edited file is a
  wrong_refusal;
- PINT (a seeded sample: `pint_fraction` of the accepted files that pass the invariants, at
  most `pint_max`): where PINT reads the text, its phase at the same barycentric TDB epochs
  equals ours to PINT_TOL_CYCLES + 1e-15 |phase| (PINT's
  long-double TDB has 0.3 ns spacing near MJD 61000: 2e-7 cycles at 700 Hz; 1e-15 relative: the
  long-double product F0 * dt, as `benchmarks/timing_model.py` measures). Where PINT refuses the
  text, or gives a non-finite phase where ours is finite, that is counted, not compared;
- astrometry (the phase above is at SSB epochs: position and proper motion never enter it):
  for every accepted file whose astrometric lines (first token RAJ DECJ PMRA PMDEC ELONG ELAT
  LAMBDA BETA PMELONG PMELAT PMLAMBDA PMBETA ECL POSEPOCH PEPOCH PX UNITS, case-blind) are
  those of its base, as written, our direction (`par_astrometry.direction_icrf`) at the three
  epochs equals PINT's of the base text (`ssb_to_psb_xyz_ICRS` of its Astrometry component,
  computed once per base) to ASTRO_TOL_RAD + (mu dt)^2 (the two agree to 1e-15 rad on the bases;
  PINT moves the position rigorously, ours linearly: they differ by second order in mu dt; a
  dropped PMRA of 5 mas/yr over 5 yr is 1e-7 rad); on the PINT-sampled share, the same against
  PINT's reading of the mutated text itself (where mu dt < 1e-3 rad).
A refusal must be an InputError (ParFileError is one) with a one-line message.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines, what_changed
from ephemeris.errors import InputError
from ephemeris.par_astrometry import direction_icrf, equatorial_astrometry
from ephemeris.parfile import ParFile
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel

ROOT = Path(__file__).resolve().parents[2]
EPOCH_MJD_INT = np.array([61200, 61900, 62600], dtype=np.int64)    # inside 2026..2032
EPOCH_MJD_FRAC = np.array([0.25, 0.5, 0.75])
F0_REL_EDIT = 1e-9
PINT_TOL_CYCLES = 1e-5
MAX_CYCLES = 2.0 ** 62
ASTRO_TOL_RAD = 1e-12
ASTRO_KEYS = {"RAJ", "DECJ", "PMRA", "PMDEC", "ELONG", "ELAT", "LAMBDA", "BETA", "PMELONG",
              "PMELAT", "PMLAMBDA", "PMBETA", "ECL", "POSEPOCH", "PEPOCH", "PX", "UNITS"}
MAS_YR_RAD_S = math.radians(1 / 3.6e6) / (365.25 * 86400)


def base_texts() -> list[str]:
    paths = sorted((ROOT / "ephemeris/data/pulsars").glob("*.par"))
    paths += [p for p in sorted((ROOT / "tests/data/par_probes").glob("*.par"))
              if "# expect: agree" in p.read_text()]
    paths += sorted((ROOT / "tests/data/real").glob("*.par"))
    out = []
    for p in paths:
        text = p.read_text(encoding="utf-8")
        try:
            TimingModel(ParFile.parse(text, source=p.name))
        except InputError:
            continue            # needs a ground conversion (observatory TZR): not a base
        out.append(text)
    return out


def epochs() -> MissionTime:
    return MissionTime.from_mjd(EPOCH_MJD_INT, EPOCH_MJD_FRAC)


def model_phase(text: str, model_class=TimingModel):
    """(cycles int array, fraction array, absolute phase?) of a par text at the fuzz epochs;
    raises as the reader does."""
    model = model_class(ParFile.parse(text, source="fuzz.par"))
    k, f = model.phase(epochs())
    return np.asarray(k), np.asarray(f, dtype=np.float64), model.has_absolute_phase


def phase_ok(k, f) -> bool:
    return bool(np.all(np.isfinite(f)) and np.all(np.abs(k.astype(np.float64)) < MAX_CYCLES))


def cycles(k, f):
    return k.astype(np.float64) + f


def _line_number(text: str, key: str):
    """(index, float value) of the single line `key value ...`, or None."""
    hits = [(i, ln.split()) for i, ln in enumerate(text.splitlines())
            if ln.split()[:1] == [key]]
    if len(hits) != 1 or len(hits[0][1]) < 2:
        return None
    try:
        value = float(hits[0][1][1].replace("D", "E"))
    except ValueError:
        return None
    return (hits[0][0], value) if math.isfinite(value) else None


def f0_edited(text: str, absolute: bool):
    """(edited text, expected phase change in cycles at the epochs) or None. The change is
    counted from PEPOCH, or from TZRMJD where the phase is absolute (counted from the TZR TOA)."""
    f0 = _line_number(text, "F0")
    pep = _line_number(text, "TZRMJD" if absolute else "PEPOCH")
    if f0 is None or pep is None:
        return None
    lines = text.splitlines()
    d_f0 = f0[1] * F0_REL_EDIT
    if d_f0 == 0.0:
        return None
    parts = lines[f0[0]].split()
    parts[1] = repr(f0[1] + d_f0)
    lines[f0[0]] = " ".join(parts)
    dt_s = ((EPOCH_MJD_INT - pep[1]) + EPOCH_MJD_FRAC) * 86400.0
    return "\n".join(lines) + "\n", d_f0 * dt_s


def check_invariants(text: str, k, f, absolute: bool, model_class=TimingModel):
    """None when both invariants hold, else (class, why)."""
    k2, f2, _ = model_phase("# fuzz: a comment line\n" + text.replace("\n", "  \n"), model_class)
    if not (np.array_equal(k2, k) and np.array_equal(f2, f)):
        return "silently_wrong", f"a comment and blanks moved the phase by {cycles(k2, f2) - cycles(k, f)}"
    edit = f0_edited(text, absolute)
    if edit is None:
        return None
    edited, expected = edit
    try:
        k3, f3, _ = model_phase(edited, model_class)
    except InputError as exc:
        return "wrong_refusal", f"F0 x (1 + 1e-9) refused: {exc}"
    moved = (k3 - k).astype(np.float64) + (f3 - f)
    big = np.abs(expected) > 1e-3
    if np.any(big) and not np.all(np.abs(moved[big] - expected[big]) <= 0.01 * np.abs(expected[big])):
        return "silently_wrong", f"F0 edit moved the phase by {moved} cycles, expected {expected}"
    return None


def pint_compare(text: str, k, f):
    """(verdict, why): verdict 'agree', 'disagree', 'pint_refused' or 'pint_nonfinite'."""
    from sim.ground.par_pint import pint_phase   # lazy: PINT costs seconds at import

    try:
        kp, fp, _ = pint_phase(text, EPOCH_MJD_INT, EPOCH_MJD_FRAC)
    except Exception as exc:      # noqa: BLE001 -- PINT refusing a text is PINT's business
        return "pint_refused", f"{ex_name(exc)}: {str(exc)[:100]}"
    if not (np.all(np.isfinite(kp)) and np.all(np.isfinite(fp))):
        return "pint_nonfinite", f"PINT phase {kp} + {fp}, ours {k} + {f}"
    d = (k.astype(np.float64) - kp) + (f - fp)
    tol = PINT_TOL_CYCLES + 1e-15 * np.abs(kp)
    if np.all(np.abs(d) <= tol):
        return "agree", ""
    return "disagree", f"ours - PINT = {d} cycles (tolerance {tol})"


def astro_lines(text: str) -> list[str]:
    """The astrometric lines of a text as written (ASTRO_KEYS first tokens), in order."""
    return [ln for ln in text.splitlines() if ln.split()[:1] and ln.split()[0].upper() in ASTRO_KEYS]


def pint_direction(text: str):
    """PINT's SSB -> pulsar ICRS unit vectors at the fuzz epochs, shape (3, 3); raises where
    PINT refuses the text."""
    from astropy.time import Time

    from sim.ground.par_pint import pint_model      # lazy: PINT costs seconds at import

    model = pint_model(text)
    comp = [c for name, c in model.components.items() if name.startswith("Astrometry")]
    epochs_tdb = Time(EPOCH_MJD_INT.astype(np.float64), EPOCH_MJD_FRAC, format="mjd", scale="tdb")
    return np.asarray(comp[0].ssb_to_psb_xyz_ICRS(epoch=epochs_tdb), dtype=np.float64)


def astro_wrong(text: str, want, max_mu_dt: float = math.inf) -> str | None:
    """'' when our direction of `text` equals `want` (PINT's, shape (3, 3)) to ASTRO_TOL_RAD +
    (mu dt)^2; None when mu dt is above `max_mu_dt` (not judged)."""
    pf = ParFile.parse(text, source="fuzz.par")
    ours = direction_icrf(pf, epochs())
    a = equatorial_astrometry(pf)
    posepoch = pf.get_mjd("POSEPOCH" if "POSEPOCH" in pf else "PEPOCH")
    n, f = epochs().diff_parts(posepoch)
    mu_dt = math.hypot(a.pmra_cosdec_mas_yr, a.pmdec_mas_yr) * MAS_YR_RAD_S * np.abs(
        n.astype(np.float64) + f)
    if not np.all(mu_dt <= max_mu_dt):
        return None
    off = np.linalg.norm(ours - want, axis=1)
    if np.all(off <= ASTRO_TOL_RAD + mu_dt ** 2):
        return ""
    return f"direction off PINT's by {off} rad at the epochs (PMRA {a.pmra_cosdec_mas_yr}, " \
           f"PMDEC {a.pmdec_mas_yr} mas/yr)"


def ex_name(exc):
    return type(exc).__name__


def _astro_verdict(text, want, tally, counter, max_mu_dt=math.inf):
    """None, or (class, why) of the astrometry oracle; counts what was judged."""
    try:
        why = astro_wrong(text, want, max_mu_dt)
    except Exception as exc:  # noqa: BLE001 -- our direction of an accepted file raised
        return "traceback", f"direction: {ex_name(exc)}: {exc}"
    tally.extra[counter + ("skipped" if why is None else "compared")] += 1
    return ("silently_wrong", "astrometry: " + why) if why else None


def fuzz_par(n: int, rng, pint_fraction: float = 0.01, pint_max: int = 400,
             model_class=TimingModel) -> Tally:
    bases = base_texts()
    tally = Tally()
    pint_done = 0
    base_dirs = {}              # base index: PINT's direction of the base text, or None
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for i in range(n):
            base = bases[i % len(bases)]
            text = mutate_lines(base, rng)
            what = f"{base.split(chr(10), 1)[0][:60]} | {what_changed(base, text)}"
            try:
                k, f, absolute = model_phase(text, model_class)
            except InputError as exc:
                tally.error(exc, (InputError,), what)
                continue
            except Exception as exc:  # noqa: BLE001 -- counted as the traceback it would be
                tally.add("traceback", what, f"{ex_name(exc)}: {exc}")
                continue
            if not phase_ok(k, f):
                kind = "non-finite phase" if not np.all(np.isfinite(f)) else \
                    "cycle count beyond 2^62 (int64 overflow)"
                tally.add("silently_wrong", what, f"accepted with a {kind}: {k} + {f}")
                continue
            try:
                bad = check_invariants(text, k, f, absolute, model_class)
            except InputError as exc:       # the same file with a comment added, refused
                bad = ("wrong_refusal", f"with a comment line: {exc}")
            except Exception as exc:  # noqa: BLE001
                bad = ("traceback", f"{ex_name(exc)}: {exc}")
            if bad is None and astro_lines(text) == astro_lines(base):
                j = i % len(bases)
                if j not in base_dirs:
                    try:
                        base_dirs[j] = pint_direction(base)
                    except Exception:  # noqa: BLE001 -- PINT refusing a base: not judged
                        base_dirs[j] = None
                if base_dirs[j] is not None:
                    bad = _astro_verdict(text, base_dirs[j], tally, "par_astro_")
            if bad is None and pint_done < pint_max and rng.random() < pint_fraction:
                pint_done += 1
                verdict, why = pint_compare(text, k, f)
                tally.extra["par_pint_" + verdict] += 1
                if verdict == "disagree":
                    bad = ("silently_wrong", "PINT: " + why)
                if bad is None and verdict == "agree":
                    try:
                        want = pint_direction(text)
                    except Exception:  # noqa: BLE001
                        want = None
                    if want is not None:
                        bad = _astro_verdict(text, want, tally, "par_pint_astro_", 1e-3)
            if bad is None:
                tally.add("ran_ok")
            else:
                tally.add(bad[0], what, bad[1])
    tally.extra["par_pint_compared"] = pint_done
    return tally
