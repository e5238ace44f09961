"""OGIP event files (`sim.formats.ogip_events.read_events`), in process, on mutated copies of
the real NICER and Fermi files in `tests/data/real` (cut to a few dozen events for speed).

Oracle (astropy, `fitsmut.astropy_seconds`): an accepted file's kept event times, seconds since
J2000 in its TIMESYS, equal astropy's reading of the same header (MJDREF + TIMEZERO + TIME) to
TIME_TOL_S (the file's float64 TIME near 4e8 s rounds to 6e-8 s; astropy's two-double sum adds
no more), and the kept rows are those inside a GTI by astropy's reading of the GTI tables
(events within TIME_TOL_S of a GTI edge are not judged). Where a header has no TIMEZERO but
TIMEZERI (+ TIMEZERF), OGIP's split TIMEZERO, the oracle adds TIMEZERI + TIMEZERF (in TIMEUNIT,
as fitsmut's TIMEZERO) to astropy's reading, as PINT's `fits_utils` reads the pair. A refusal is
a FormatError (an InputError) with one line naming the file.

Inputs: the first len(FIXED) inputs are fixed header edits of the time keywords (TIMEZERO in
EVENTS only or in every table, TIMEZERO split into TIMEZERI + TIMEZERF, MJDREFI + 1 d, MJDREFF
+ 0.25 d: a reader that ignores one of them is seen even in the quick run); the rest are the
seeded `fitsmut.mutate_table_file` mutations.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from astropy import units as u
from astropy.io import fits

from benchmarks.fuzzing.fitsmut import (astropy_seconds, events_with_gti_around,
                                        hdul_from_bytes, mission_seconds, mutate_table_file,
                                        to_bytes)
from benchmarks.fuzzing.outcomes import Tally
from ephemeris.errors import InputError
from sim.formats.ogip_events import read_events

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT / "tests/data/real"
TIME_TOL_S = 1e-6
N_EVENTS = 40
EVENT_COLUMNS = ("TIME", "PI", "ENERGY", "PSRJ0030+0451")      # the columns the reader uses


def base_files() -> list[bytes]:
    """Small copies of the real event files: the first N_EVENTS events and the GTIs around
    them, and only the columns the reader uses."""
    out = []
    for name in ("J0218_nicer_2070030405_cleanfilt_cut_bary.evt",
                 "J0030+0451_w323_ft1weights.fits"):
        with fits.open(REAL / name, memmap=False) as src:
            ev = src["EVENTS"]
            keep_cols = [c for c in ev.columns if c.name.upper() in EVENT_COLUMNS]
            data = fits.BinTableHDU.from_columns(keep_cols).data[:N_EVENTS]
            out.append(events_with_gti_around(src, data))
    return out


# (description, base index, {HDU name: {key: value, or None to remove}})
FIXED = [
    ("[EVENTS] TIMEZERO = 2.5", 0, {"EVENTS": {"TIMEZERO": 2.5}}),
    ("[EVENTS, GTI] TIMEZERO = -1.25", 1, {"EVENTS": {"TIMEZERO": -1.25},
                                           "GTI": {"TIMEZERO": -1.25}}),
    ("[EVENTS, GTI] TIMEZERO split: TIMEZERI = 100, TIMEZERF = 0.5", 0,
     {h: {"TIMEZERO": None, "TIMEZERI": 100, "TIMEZERF": 0.5} for h in ("EVENTS", "GTI")}),
    ("[all] MJDREFI + 1", 1, {h: {"MJDREFI": 51911} for h in ("PRIMARY", "EVENTS", "GTI")}),
    ("[all] MJDREFF + 0.25", 0, {h: {"MJDREFF": 0.250777592592592593}
                                for h in ("PRIMARY", "EVENTS", "GTI")}),
]


def fixed_mutation(raw: bytes, edits: dict) -> bytes:
    hdul = hdul_from_bytes(raw)
    for name, keys in edits.items():
        header = hdul[0].header if name == "PRIMARY" else hdul[name].header
        for key, value in keys.items():
            if value is None:
                header.remove(key, ignore_missing=True, remove_all=True)
            else:
                header[key] = value
    return to_bytes(hdul)


def split_timezero_s(hdu, primary) -> float:
    """TIMEZERI + TIMEZERF in seconds where no TIMEZERO is given (else 0): OGIP's split
    TIMEZERO, read as PINT's fits_utils reads it (TIMEZERI present), in TIMEUNIT."""
    def key(name):
        for h in (hdu.header, primary.header):
            if name in h:
                return h[name]
        return None

    if key("TIMEZERO") is not None or key("TIMEZERI") is None:
        return 0.0
    unit = u.Unit(str(key("TIMEUNIT") or "s").strip().lower() or "s")
    return (float(key("TIMEZERI")) + float(key("TIMEZERF") or 0.0)) * float((1 * unit).to_value(u.s))


def seconds(hdu, primary, column):
    return astropy_seconds(hdu, primary, column) + split_timezero_s(hdu, primary)


def expected_rows(hdul) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(event seconds, inside-GTI mask, near-an-edge mask) by astropy's reading."""
    primary, ev = hdul[0], hdul["EVENTS"]
    t = seconds(ev, primary, "TIME")
    gtis = [h for h in hdul[1:] if h.name.upper().startswith(("GTI", "STDGTI"))]
    if not gtis:
        return t, np.ones(len(t), bool), np.zeros(len(t), bool)
    inside = np.zeros(len(t), bool)
    edge = np.zeros(len(t), bool)
    for g in gtis:
        a, b = seconds(g, primary, "START"), seconds(g, primary, "STOP")
        for lo, hi in zip(a, b):
            inside |= (t >= lo) & (t < hi)
            edge |= (np.abs(t - lo) < TIME_TOL_S) | (np.abs(t - hi) < TIME_TOL_S)
    return t, inside, edge


def judge(path: Path, raw: bytes, reader=read_events):
    """(class, why) of one file."""
    try:
        got = reader(path)
    except InputError as exc:
        if "\n" in str(exc).strip() or str(path) not in str(exc):
            return "traceback", f"refusal not one line naming the file: {exc}"
        return "clear_error", ""
    except Exception as exc:  # noqa: BLE001 -- the traceback the CLI would show
        return "traceback", f"{type(exc).__name__}: {exc}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hdul = hdul_from_bytes(raw)
            t, inside, edge = expected_rows(hdul)
    except Exception as exc:  # noqa: BLE001 -- astropy cannot read what we accepted
        return "silently_wrong", f"accepted; astropy cannot interpret it: {type(exc).__name__}: {exc}"
    ours = mission_seconds(got.times)
    if not np.all(np.isfinite(ours)):
        return "silently_wrong", "accepted with non-finite event times"
    judged = ~edge
    want = np.flatnonzero(inside & judged)
    have = got.rows[judged[got.rows]]
    if not np.array_equal(np.sort(have), want):
        return "silently_wrong", f"kept rows {got.rows[:8]}..., astropy's GTIs keep {np.flatnonzero(inside)[:8]}..."
    err = np.abs(ours - t[got.rows])
    if len(err) and not np.all(err <= TIME_TOL_S):
        return "silently_wrong", f"event times differ from astropy's by up to {np.max(err):.3g} s"
    return "ran_ok", ""


def fuzz_events(n: int, rng, workdir: Path, reader=read_events) -> Tally:
    bases = base_files()
    tally = Tally()
    path = workdir / "fuzz_events.fits"
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for i in range(n):
            if i < len(FIXED):
                what, b, edits = FIXED[i]
                raw = fixed_mutation(bases[b], edits)
            else:
                raw, what = mutate_table_file(bases[i % len(bases)], rng, ("EVENTS",),
                                              ("TIME", "PI", "ENERGY"))
            path.write_bytes(raw)
            cls, why = judge(path, raw, reader)
            tally.add(cls, what, why)
    return tally
