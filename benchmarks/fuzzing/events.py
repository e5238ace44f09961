"""OGIP event files (`sim.formats.ogip_events.read_events`), in process, on mutated copies of
the real NICER and Fermi files in `tests/data/real` (cut to a few dozen events for speed).

Oracle (astropy, `fitsmut.astropy_seconds`): an accepted file's kept event times, seconds since
J2000 in its TIMESYS, equal astropy's reading of the same header (MJDREF + TIMEZERO + TIME) to
TIME_TOL_S (the file's float64 TIME near 4e8 s rounds to 6e-8 s; astropy's two-double sum adds
no more), and the kept rows are those inside a GTI by astropy's reading of the GTI tables
(events within TIME_TOL_S of a GTI edge are not judged). A refusal is a FormatError (an
InputError) with one line naming the file.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from astropy.io import fits

from benchmarks.fuzzing.fitsmut import (astropy_seconds, hdul_from_bytes, mission_seconds,
                                        mutate_table_file, to_bytes)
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
            t0, t1 = float(data["TIME"].min()), float(data["TIME"].max())
            gti = src["GTI"]
            keep = (gti.data["STOP"] >= t0 - 1e4) & (gti.data["START"] <= t1 + 1e4)
            hdul = fits.HDUList([fits.PrimaryHDU(header=src[0].header),
                                 fits.BinTableHDU(data, header=ev.header, name="EVENTS"),
                                 fits.BinTableHDU(gti.data[keep], header=gti.header, name="GTI")])
            out.append(to_bytes(hdul))
    return out


def expected_rows(hdul) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(event seconds, inside-GTI mask, near-an-edge mask) by astropy's reading."""
    primary, ev = hdul[0], hdul["EVENTS"]
    t = astropy_seconds(ev, primary, "TIME")
    gtis = [h for h in hdul[1:] if h.name.upper().startswith(("GTI", "STDGTI"))]
    if not gtis:
        return t, np.ones(len(t), bool), np.zeros(len(t), bool)
    inside = np.zeros(len(t), bool)
    edge = np.zeros(len(t), bool)
    for g in gtis:
        a, b = astropy_seconds(g, primary, "START"), astropy_seconds(g, primary, "STOP")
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
            raw, what = mutate_table_file(bases[i % len(bases)], rng, ("EVENTS",),
                                          ("TIME", "PI", "ENERGY"))
            path.write_bytes(raw)
            cls, why = judge(path, raw, reader)
            tally.add(cls, what, why)
    return tally
