"""Tempo2 .tim files (`sim.formats.tim`), in process: written TOAs read back, and mutated texts.

Inputs: (a) a random set of TOAs (TDB epochs in 2026..2032, errors, and flags that differ from
TOA to TOA: H-test, chi2, photons, sometimes a pulse number and -i/-f) written by `write_tim`;
(b) that text mutated (`textmut.mutate_lines`). Oracles for an accepted file:
- every TOA has a finite MJD, a finite positive error and a finite, non-negative frequency
  (a TOA's uncertainty is a positive number; 0 MHz means infinite frequency);
- invariant: a comment line added before every line changes nothing (comments carry no TOA);
- round trip (a): every TOA read equals its line as written (the text the writer produced,
  split by hand): the MJD read exactly as the written decimal string (`decimal`, to 5e-17 d,
  half the last written digit; 1 ns is 1.2e-14 d), the written MJD within 2e-16 d (17 ps) of
  astropy.time's two-part JD of the same TDB epoch (JD 2451545.0 + the seconds and the
  fraction as TimeDeltas), and the flags read equal to the -key value pairs written;
- untouched lines (b): every TOA line the mutation left as written (present once, its name on
  no other line) is read so (a command or line that changes other TOAs, or drops them, is seen);
- PINT (a seeded sample, `pint_fraction`): where PINT's `get_TOAs` reads the same file, it
  finds the same number of TOAs at the same MJDs to 1.5 ns, and each TOA's flags as PINT reads
  them (less the format and name PINT adds itself; -pn as PINT's pulse_number) equal ours.
"""

from __future__ import annotations

import warnings
from decimal import Decimal
from pathlib import Path

import numpy as np
from astropy.time import Time

from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines, what_changed
from ephemeris.errors import InputError
from ephemeris.timescales import MissionTime
from sim.formats.tim import read_tim, write_tim

TOL_DAYS = 1e-9 / 86400
WRITTEN_TOL_D = Decimal("5e-17")      # half the last of the 16 written decimals
ASTROPY_TOL_D = Decimal("2e-16")      # 17 ps: astropy's two doubles, and the written rounding
PINT_OWN_FLAGS = {"format", "name"}      # flags PINT adds to every TOA itself
T_START_S, T_END_S = 8.2e8, 1.0e9     # 2026-01 .. 2031-09 TDB, seconds since J2000


def toa_records(rng, n: int) -> tuple[list[dict], MissionTime]:
    sec = np.sort(rng.integers(int(T_START_S), int(T_END_S), n))
    t = MissionTime(sec.astype(np.int64), rng.uniform(0, 1, n))
    recs = [{"status": "ok", "toa": t[i], "sigma_us": float(rng.uniform(0.05, 50)),
             "h_test": float(rng.uniform(5, 500)), "mismatch": {"chi2": float(rng.uniform(0, 9))},
             "n_events": int(rng.integers(10, 10**6))} for i in range(n)]
    if rng.random() < 0.5:
        for r in recs:
            r["pulse_number"] = int(rng.integers(-10**12, 10**12))
    return recs, t


def written_toas(text: str) -> dict[str, tuple[str, dict]]:
    """{name: (MJD string, flags)} of the TOA lines of a text as the writer produced it, split
    by hand (FORMAT 1: name freq MJD error site, then -key value pairs)."""
    out = {}
    for ln in text.splitlines()[1:]:                       # line 1 is FORMAT 1
        parts = ln.split()
        out[parts[0]] = (parts[2], {parts[k][1:]: parts[k + 1]
                                    for k in range(5, len(parts) - 1, 2)})
    return out


def astropy_mjd2(t: MissionTime) -> list[Decimal]:
    """The exact MJD (TDB) of astropy's two-double JD of each epoch: JD 2451545.0 plus the whole
    seconds (exact as a double below 2^53) as a TimeDelta, which astropy divides by 86400 in two
    doubles, plus the fraction as a TimeDelta (within 2e-17 d of the exact sum; the seconds / 86400
    in one double that this oracle used before is up to 1e-12 d = 90 ns off)."""
    from astropy.time import TimeDelta

    jd = Time(np.full(len(t.sec), 2451545.0), format="jd", scale="tdb") \
        + TimeDelta(t.sec.astype(np.float64), format="sec") \
        + TimeDelta(np.asarray(t.frac, np.float64), format="sec")
    return [Decimal(float(a)) - Decimal("2400000.5") + Decimal(float(b))
            for a, b in zip(jd.jd1, jd.jd2)]


def toa_as_written(toa, mjd_text: str, flags: dict, astropy_d: Decimal) -> str:
    """'' when a TOA read equals its written line: MJD, flags (see module)."""
    got = Decimal(str(toa.mjd))
    if abs(got - Decimal(mjd_text)) > WRITTEN_TOL_D:
        return (f"TOA {toa.name} read at MJD {got}, written {mjd_text} "
                f"({float(got - Decimal(mjd_text)) * 86400e9:.3g} ns off)")
    if abs(Decimal(mjd_text) - astropy_d) > ASTROPY_TOL_D:
        return f"TOA {toa.name} written at MJD {mjd_text}, astropy: {astropy_d}"
    if dict(toa.flags) != flags:
        return f"TOA {toa.name} flags read {dict(toa.flags)}, written {flags}"
    return ""


def toas_wrong(toas) -> str:
    for t in toas:
        if not (t.mjd.is_finite() and np.isfinite(t.error_us) and t.error_us > 0
                and np.isfinite(t.freq_mhz) and t.freq_mhz >= 0):
            return f"accepted TOA {t.name}: MJD {t.mjd}, error {t.error_us} us, {t.freq_mhz} MHz"
    return ""


def pint_wrong(path: Path, toas) -> tuple[str, str]:
    """(verdict, why) by PINT's reader: 'agree', 'disagree', 'pint_refused' or 'not_comparable'."""
    from pint.toa import get_TOAs   # lazy: PINT costs seconds at import

    try:
        pt = get_TOAs(str(path), ephem="de421", include_bipm=False, planets=False,
                      usepickle=False)
        mjd = np.asarray(pt.table["tdbld"], dtype=np.longdouble)     # TDB MJD; site @
        pflags = [{k: str(v) for k, v in f.items() if k not in PINT_OWN_FLAGS}
                  for f in pt.table["flags"]]
    except Exception as exc:  # noqa: BLE001 -- PINT refusing is PINT's business
        return "pint_refused", f"{type(exc).__name__}"
    ours = np.array([np.longdouble(str(t.mjd)) for t in toas])
    if len(ours) != len(mjd) or np.any(np.abs(np.sort(ours) - np.sort(mjd)) > TOL_DAYS * 1.5):
        return "disagree", f"PINT reads {len(mjd)} TOAs, ours {len(ours)}"
    if "pulse_number" in pt.table.colnames:          # PINT moves -pn to its own column
        for f, pn in zip(pflags, np.asarray(pt.table["pulse_number"], np.float64)):
            if np.isfinite(pn):
                f["pn"] = pn

    def key(fl):    # -pn compared as a number: PINT keeps it as a float
        return sorted((k, float(v) if k == "pn" else v) for k, v in fl.items())

    try:
        ours_keys = sorted(key(dict(t.flags)) for t in toas)
    except ValueError:                  # our -pn is no number: PINT's reading is not comparable
        return "not_comparable", "pn"
    if sorted(map(key, pflags)) != ours_keys:
        return "disagree", f"PINT reads the flags {pflags[:2]}..., ours {[t.flags for t in toas][:2]}..."
    return "agree", ""


def unchanged_toas(base: str, text: str) -> dict[str, int]:
    """{name: index of the written epoch} of the TOA lines of `base` left as they were in the
    mutated `text`: present once, unedited, and no other line of `text` starting with the name."""
    lines = text.splitlines()
    firsts = [ln.split()[0] if ln.split() else "" for ln in lines]
    out = {}
    for i, ln in enumerate(base.splitlines()[1:]):          # line 1 is FORMAT 1
        name = ln.split()[0]
        if lines.count(ln) == 1 and firsts.count(name) == 1:
            out[name] = i
    return out


def mutated_wrong(toas, base: str, text: str, written: MissionTime) -> str:
    """'' when every TOA line the mutation left alone is read, at its written epoch (astropy)."""
    keep = unchanged_toas(base, text)
    read = {t.name: t for t in toas}
    want = astropy_mjd2(written)
    lines = written_toas(base)
    for name, i in keep.items():
        if name not in read:
            return f"an unchanged TOA line ({name}) was dropped"
        why = toa_as_written(read[name], *lines[name], want[i])
        if why:
            return "unchanged " + why
    return ""


def judge(path: Path, text: str, written: MissionTime | None, check_pint: bool, reader,
          base: str | None = None):
    """Outcome of one text; `written` the epochs written, `base` (for a mutated text) the
    unmutated one: its untouched TOA lines must still read at their epochs."""
    path.write_text(text, errors="replace")
    try:
        toas = reader(path)
        commented = path.with_suffix(".c.tim")
        commented.write_text("".join(f"# c\n{ln}\n" for ln in text.splitlines()),
                             errors="replace")
        again = reader(commented)
    except InputError as exc:
        if "\n" in str(exc).strip():
            return "traceback", f"refusal not one line: {exc}", None
        return "clear_error", "", None
    except Exception as exc:  # noqa: BLE001
        return "traceback", f"{type(exc).__name__}: {exc}", None
    why = toas_wrong(toas)
    if not why and [(t.name, t.mjd) for t in again] != [(t.name, t.mjd) for t in toas]:
        why = "a comment line before every line changed the TOAs"
    if not why and base is not None:
        why = mutated_wrong(toas, base, text, written)
    elif not why and written is not None:
        want = astropy_mjd2(written)
        lines = list(written_toas(text).items())
        if len(toas) != len(want) or [t.name for t in toas] != [n for n, _ in lines]:
            why = f"round trip: {len(toas)} TOAs read, {len(want)} written"
        for t, (_, (mjd_text, flags)), w in zip(toas, lines, want):
            why = why or toa_as_written(t, mjd_text, flags, w)
        why = why and "round trip: " + why
    verdict = None
    if not why and check_pint:
        verdict, pwhy = pint_wrong(path, toas)
        why = pwhy if verdict == "disagree" else ""
    return ("silently_wrong" if why else "ran_ok"), why, verdict


def fuzz_tim(n: int, rng, workdir: Path, pint_fraction: float = 0.02, pint_max: int = 40,
             reader=read_tim) -> Tally:
    tally = Tally()
    path = workdir / "fuzz.tim"
    n_pint = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(n):
            recs, t = toa_records(rng, int(rng.integers(1, 12)))
            inst = ["", "", "XTI", "LAT", "SEXTANT XTI"][int(rng.integers(5))]
            write_tim(path, recs, telescope=inst and "NICER", instrument=inst)
            base = path.read_text()
            mutated = i % 2 == 1
            text = mutate_lines(base, rng) if mutated else base
            ask_pint = n_pint < pint_max and rng.random() < pint_fraction
            cls, why, verdict = judge(path, text, t, ask_pint, reader,
                                      base if mutated else None)
            if verdict is not None:
                n_pint += 1
                tally.extra["tim_pint_" + verdict] += 1
            tally.add(cls, what_changed(base, text) if mutated else "written", why)
    return tally
