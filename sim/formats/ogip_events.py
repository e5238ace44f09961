"""OGIP event files (NICER, RXTE, XMM-Newton, Fermi-LAT FT1): photon times, energies, weights.

Reads the EVENTS table (RXTE: XTE_SE; or any table with HDUCLAS1 = EVENTS) with astropy.io.fits
and turns the TIME column into the project's time type without passing through a float MJD:

    t = MJDREF + TIMEZERO + TIME   (TIMEUNIT s),   MJDREF = MJDREFI + MJDREFF or MJDREF,
                                                    TIMEZERO = TIMEZERI + TIMEZERF or TIMEZERO

(both forms of one keyword present: they must agree; TIME a 64-bit column, D or scaled K)

The integer and fractional parts are carried separately (MJDREF from the keyword's decimal text),
so the only rounding is the file's own float64 TIME (2^-24 s near 4e8 s). The result is a
`MissionTime` counting seconds since J2000.0 *in the file's time scale* (`EventList.timesys`,
TT or TDB; JD 2451545.0 of that scale), with TIMEREF saying where the clock sat (LOCAL at the
craft, GEOCENTRIC, or SOLARSYSTEM = already barycentred).

Keywords are read from the table's header, then the primary header. What is absent or not
understood is refused with a `FormatError` naming the file, extension and keyword: TIMESYS
other than TT/TDB (UTC, TAI, GPS ... by name), TIMEREF other than LOCAL/GEOCENTRIC/SOLARSYSTEM,
TIMEUNIT other than s/d, a missing TIME column or MJDREF. GTIs come from every GTI/STDGTI
extension (XMM-Newton STDGTInn per CCD when the events carry CCDNR; otherwise their union).
Energies: ENERGY with its TUNIT (eV, keV, MeV), or PI with the mission's channel width
(NICER 10 eV, XMM-Newton 1 eV); a keV band cut on a mission without a known PI scale (RXTE)
is refused by name, a cut in PI channels works everywhere.

Bounds, each refused by name: a file over `MAX_FITS_BYTES`; a truncated or damaged file (its
tables shorter than their headers say); MJDREF outside MJD `MJD_RANGE` and a TIMEZERO that is not
a finite number; times (MJDREF + TIMEZERO + TIME) outside MJD `MJD_RANGE` (1960-2100: the
X-ray era, and what a time column in the wrong unit falls out of); an empty GTI table (no good
time at all: --no-gti keeps every photon instead). TIMEUNIT d is refused: a float64 TIME in days
resolves 1 us only over 2 years from MJDREF, and no mission we read writes it.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np
from astropy.io import fits

from ephemeris.constants import MJD_J2000
from ephemeris.errors import InputFileMissing
from ephemeris.timescales import MissionTime
from sim.formats import FormatError

EVENT_EXTNAMES = ("EVENTS", "XTE_SE")
TIMESYS_SUPPORTED = ("TT", "TDB")
TIMEREF_ALIASES = {"LOCAL": "LOCAL", "GEOCENTRIC": "GEOCENTRIC", "GEOCENTER": "GEOCENTRIC",
                   "SOLARSYSTEM": "SOLARSYSTEM"}
TIMEUNIT_S = {"S": 1.0}
FITS_BLOCK_BYTES = 2880       # FITS standard 4.0, 3.1: every HDU fills whole blocks
MJD_RANGE = (36_934.0, 88_069.0)          # 1960-01-01 .. 2100-01-01
MAX_FITS_BYTES = 4 * 1024**3
# keV per PI channel (and offset) by TELESCOP, where the mission defines one linear scale.
PI_KEV_PER_CHANNEL = {"NICER": 0.01, "XMM": 0.001}
ENERGY_UNIT_KEV = {"EV": 1e-3, "KEV": 1.0, "MEV": 1e3, "GEV": 1e6}
_GTI_RE = re.compile(r"^(STD)?GTI(\d*)$")


@dataclass(frozen=True)
class EventList:
    """Photons kept from one event file (after GTI, band and weight cuts)."""

    path: str
    telescope: str
    instrument: str
    object_name: str
    timesys: str                 # "TT" or "TDB": the scale of `times`
    timeref: str                 # "LOCAL", "GEOCENTRIC" or "SOLARSYSTEM"
    times: MissionTime           # seconds since J2000.0 in `timesys`
    rows: np.ndarray             # row index in the EVENTS table of each kept photon
    energies_kev: np.ndarray | None
    pi: np.ndarray | None
    weights: np.ndarray | None
    gti_start: MissionTime       # union of the GTIs used (same scale as `times`)
    gti_stop: MissionTime
    n_rows: int
    n_outside_gti: int
    n_outside_band: int
    n_below_weight: int

    def __len__(self):
        return len(self.rows)

    @property
    def exposure_s(self) -> float:
        return float(np.sum(self.gti_stop - self.gti_start)) if len(self.gti_start.sec) else 0.0


# ---- keywords ------------------------------------------------------------------------------------

def _where(path, hdu) -> str:
    return f"{path} [{hdu.name}]"


def scalar_column(path, hdu, name):
    """Column `name` (present) as a 1-D array: a vector column (TFORM 2D: several values a row)
    is refused by name, not left to fail deep inside numpy."""
    names = [c.upper() for c in hdu.columns.names]
    col = hdu.columns[names.index(name.upper())]
    if col.format.repeat != 1 or col.dim:
        raise FormatError(f"{_where(path, hdu)}: column {col.name} is a vector (TFORM "
                          f"{col.format}{', TDIM ' + str(col.dim) if col.dim else ''}): one "
                          "value a row is read")
    return hdu.data[col.name]


def _check_time_format(path, hdu, name) -> None:
    """A time column must be 64-bit: TFORM D (float64), or K (int64) scaled by TSCAL (a
    fixed-point time). A 32-bit float (E) has a 16 s step at 2e8 s, an int32 (J) or an unscaled
    int64 a whole second: too coarse for pulse timing, refused by name."""
    names = [c.upper() for c in hdu.columns.names]
    col = hdu.columns[names.index(name.upper())]
    letter = col.format.format
    if letter == "D" or (letter == "K" and col.bscale not in (None, 1, 1.0)):
        return
    why = {"E": "32-bit float: a 16 s step at 2e8 s", "J": "32-bit integer: whole seconds",
           "I": "16-bit integer", "K": "64-bit integer without TSCAL: whole seconds"}
    raise FormatError(f"{_where(path, hdu)}: column {col.name} is TFORM {col.format} "
                      f"({why.get(letter, 'not a number of 64 bits')}): a time column must be "
                      "64-bit float (D) or a 64-bit integer scaled by TSCAL (K)")


def _keyword(path, hdu, primary, key, required=True):
    for h in (hdu.header, primary.header):
        if key in h:
            try:
                return h[key]
            except (fits.VerifyError, ValueError) as exc:    # a damaged card: astropy's words
                first = str(exc).strip().splitlines()[0][:120]
                raise FormatError(f"{_where(path, hdu)}: keyword {key} unreadable "
                                  f"({first})") from None
    if required:
        raise FormatError(f"{_where(path, hdu)}: keyword {key} missing")
    return None


def _decimal_keyword(path, hdu, primary, key) -> Decimal | None:
    """A numeric keyword's value from its card text (keeps all written digits)."""
    for h in (hdu.header, primary.header):
        if key in h:
            text = h.cards[key].image[10:].split("/")[0].strip().upper().replace("D", "E")
            try:
                return Decimal(text)
            except (InvalidOperation, ValueError):
                raise FormatError(f"{_where(path, hdu)}: keyword {key} = {text!r} is not "
                                  "a number") from None
    return None


# two values of one quantity (MJDREF against MJDREFI + MJDREFF, TIMEZERO against TIMEZERI +
# TIMEZERF) closer than this agree: 1 ns, far below a photon time's own float64 rounding
SPLIT_AGREE_S = 1e-9


def split_keyword(path, hdu, primary, key, unit_s) -> Decimal | None:
    # MJDREF -> MJDREFI/MJDREFF, TIMEZERO -> TIMEZERI/TIMEZERF (8-character FITS keywords)
    """A keyword the OGIP/FITS time conventions may write whole (KEY) or split into an integer
    and a fractional part (KEYI + KEYF: OGIP/93-003, FITS 4.0 sec. 9.2.2; PINT's
    pint.fits_utils.read_fits_event_mjds reads TIMEZERI + TIMEZERF when TIMEZERO is absent).
    Both forms present and disagreeing by more than SPLIT_AGREE_S (`unit_s` seconds per unit):
    refused naming both (PINT would silently take the whole form, we cannot tell which is
    meant); one half of the split pair alone: refused naming the missing half."""
    stem = key[:7]
    kint, kfrac = stem + "I", stem + "F"
    whole = _decimal_keyword(path, hdu, primary, key)
    ipart = _decimal_keyword(path, hdu, primary, kint)
    fpart = _decimal_keyword(path, hdu, primary, kfrac)
    if (ipart is None) != (fpart is None):
        given, missing = (kint, kfrac) if fpart is None else (kfrac, kint)
        raise FormatError(f"{_where(path, hdu)}: keyword {given} without {missing} (the split "
                          f"{key} needs both parts)")
    if ipart is None:
        return whole
    for name, v in ((kint, ipart), (kfrac, fpart)):
        if not v.is_finite():
            raise FormatError(f"{_where(path, hdu)}: keyword {name} = {v} is not finite")
    split = ipart + fpart
    if whole is not None and (not whole.is_finite()
                              or abs(whole - split) * Decimal(unit_s) > Decimal(SPLIT_AGREE_S)):
        raise FormatError(f"{_where(path, hdu)}: keyword {key} = {whole} disagrees with "
                          f"{kint} + {kfrac} = {split} (which one is meant?)")
    return split


def reference_epoch(path, hdu, primary) -> tuple[int, float]:
    """MJDREF (MJDREFI + MJDREFF, or MJDREF) as (int seconds, fraction) since J2000.0."""
    mjd = split_keyword(path, hdu, primary, "MJDREF", 86_400)
    if mjd is None:
        raise FormatError(f"{_where(path, hdu)}: keyword MJDREF (or MJDREFI + MJDREFF) "
                          "missing")
    if not (mjd.is_finite() and MJD_RANGE[0] <= mjd <= MJD_RANGE[1]):
        raise FormatError(f"{_where(path, hdu)}: MJDREF = {mjd} outside MJD "
                          f"{MJD_RANGE[0]:.0f} .. {MJD_RANGE[1]:.0f} (1960-2100)")
    s = (mjd - Decimal(repr(MJD_J2000))) * 86_400
    whole = int(s.to_integral_value(rounding="ROUND_FLOOR"))
    return whole, float(s - whole)


def time_system(path, hdu, primary) -> tuple[str, str]:
    """(TIMESYS, TIMEREF) checked against what this reader supports."""
    timesys = str(_keyword(path, hdu, primary, "TIMESYS")).strip().upper()
    if timesys not in TIMESYS_SUPPORTED:
        raise FormatError(f"{_where(path, hdu)}: TIMESYS {timesys} not supported "
                          f"(supported: {', '.join(TIMESYS_SUPPORTED)})")
    raw = str(_keyword(path, hdu, primary, "TIMEREF")).strip().upper()
    if raw not in TIMEREF_ALIASES:
        raise FormatError(f"{_where(path, hdu)}: TIMEREF {raw} not supported "
                          "(supported: LOCAL, GEOCENTRIC, SOLARSYSTEM)")
    timeref = TIMEREF_ALIASES[raw]
    if timeref == "SOLARSYSTEM" and timesys != "TDB":
        raise FormatError(f"{_where(path, hdu)}: TIMEREF SOLARSYSTEM with TIMESYS {timesys}: "
                          "barycentred times must be TDB")
    return timesys, timeref


def column_times(path, hdu, primary, column="TIME") -> MissionTime:
    """A time column of a table as MissionTime in the table's TIMESYS (MJDREF + TIMEZERO + t)."""
    names = [c.upper() for c in hdu.columns.names]
    if column not in names:
        raise FormatError(f"{_where(path, hdu)}: column {column} missing")
    unit = str(_keyword(path, hdu, primary, "TIMEUNIT", required=False) or "s").strip().upper()
    if unit not in TIMEUNIT_S:
        raise FormatError(f"{_where(path, hdu)}: TIMEUNIT {unit} not supported (s only: a "
                          "float64 time in days is too coarse for pulse timing)")
    scale = TIMEUNIT_S[unit]
    ref_sec, ref_frac = reference_epoch(path, hdu, primary)
    tz_dec = split_keyword(path, hdu, primary, "TIMEZERO", scale)
    tz = 0.0 if tz_dec is None else float(tz_dec) * scale
    if not math.isfinite(tz):
        raise FormatError(f"{_where(path, hdu)}: keyword TIMEZERO = {tz_dec} is not finite")
    col_unit = str(hdu.columns[names.index(column)].unit or "s").strip().lower()
    if col_unit not in ("s", "sec", "second", "seconds"):
        # TUNIT says what the numbers are; seconds is the only unit read (TIME in days squeezed
        # every photon next to MJDREF, status ok)
        raise FormatError(f"{_where(path, hdu)}: column {column} in {col_unit!r}: only seconds "
                          "(TUNIT s) are read")
    _check_time_format(path, hdu, column)
    t = np.asarray(scalar_column(path, hdu, column), dtype=np.float64) * scale
    if not np.all(np.isfinite(t)):
        raise FormatError(f"{_where(path, hdu)}: column {column} has non-finite values")
    _check_epochs(path, hdu, column, ref_sec + tz, t)
    whole = np.floor(t)
    tz_whole = math.floor(tz)
    return MissionTime(ref_sec + tz_whole + whole.astype(np.int64),
                       ref_frac + (tz - tz_whole) + (t - whole))


def _check_epochs(path, hdu, column, offset_s: float, t: np.ndarray) -> None:
    """MJDREF + TIMEZERO + TIME inside MJD_RANGE (in float: the range is checked before the
    exact two-part sum, which a huge value would overflow)."""
    if t.size == 0:
        return
    lo_s, hi_s = ((m - MJD_J2000) * 86_400.0 for m in MJD_RANGE)
    first, last = offset_s + float(np.min(t)), offset_s + float(np.max(t))
    if not (lo_s <= first and last <= hi_s):
        bad = first if first < lo_s else last
        raise FormatError(f"{_where(path, hdu)}: column {column}: MJDREF + TIMEZERO + {column} "
                          f"reaches MJD {MJD_J2000 + bad / 86_400.0:.6g}, outside "
                          f"{MJD_RANGE[0]:.0f} .. {MJD_RANGE[1]:.0f} (1960-2100; a time "
                          "column in the wrong unit?)")


# ---- extensions ----------------------------------------------------------------------------------

def _event_hdu(path, hdul):
    for hdu in hdul[1:]:
        name = hdu.name.upper()
        if name in EVENT_EXTNAMES or str(hdu.header.get("HDUCLAS1", "")).upper() == "EVENTS":
            if hdu.data is None or not hasattr(hdu, "columns"):
                raise FormatError(f"{path} [{hdu.name}]: events extension has no table")
            return hdu
    names = ", ".join(h.name for h in hdul)
    raise FormatError(f"{path}: no EVENTS extension (extensions: {names})")


def _gti_mask(path, hdul, primary, evt_hdu, times: MissionTime, apply_gti=True):
    """Mask of events inside the GTIs and the GTIs' union as (start, stop) MissionTimes
    (without `apply_gti`: every event, and no GTI is read)."""
    gtis = [h for h in hdul[1:] if _GTI_RE.match(h.name.upper())]
    for h in gtis if apply_gti else ():
        if h.data is None or len(h.data) == 0:
            raise FormatError(f"{_where(path, h)}: GTI table has no rows (no good time at all; "
                              "--no-gti keeps every photon)")
    if not gtis or not apply_gti:
        return np.ones(len(times.sec), bool), MissionTime(np.zeros(0, np.int64)), \
            MissionTime(np.zeros(0, np.int64))
    ccd = None
    if len(gtis) > 1 and "CCDNR" in [c.upper() for c in evt_hdu.columns.names]:
        ccd = np.asarray(scalar_column(path, evt_hdu, "CCDNR"))
    mask = np.zeros(len(times.sec), bool)
    starts, stops = [], []
    evt_sys = str(_keyword(path, evt_hdu, primary, "TIMESYS")).strip().upper()
    for h in gtis:
        # the GTI's own TIMESYS (its or the primary's) is the scale of START/STOP: compared
        # with the events' in that scale only (TT and UTC differ by ~69 s)
        # (absent from the GTI and the primary: the FITS time standard's default, UTC)
        gti_sys = _keyword(path, h, primary, "TIMESYS", required=False)
        gti_sys = "UTC" if gti_sys is None else str(gti_sys)
        if gti_sys.strip().upper() != evt_sys:
            raise FormatError(f"{_where(path, h)}: TIMESYS {gti_sys.strip() or repr(gti_sys)} "
                              f"differs from the events' {evt_sys} (GTIs in another time scale "
                              "are not converted)")
        start = column_times(path, h, primary, "START")
        stop = column_times(path, h, primary, "STOP")
        _check_gti_rows(path, h, start, stop)
        starts.append(start)
        stops.append(stop)
        inside = _inside(times, start, stop)
        m = _GTI_RE.match(h.name.upper())
        if ccd is not None and m.group(2):
            inside &= ccd == int(m.group(2))
        mask |= inside
    return mask, MissionTime.concatenate(starts), MissionTime.concatenate(stops)


def _check_gti_rows(path, hdu, start: MissionTime, stop: MissionTime) -> None:
    """Refuse, by row, a GTI that ends before it starts or overlaps another of the same table:
    a GTI table lists disjoint intervals (OGIP/94-003 and every HEASoft tool write them sorted
    and disjoint; stingray's check_gtis refuses both too), so either is a damaged value -- a
    corrupted START that reaches back years would otherwise make every event good time."""
    length = stop - start
    bad = length < 0
    if np.any(bad):
        k = int(np.argmax(bad))
        raise FormatError(f"{_where(path, hdu)}: STOP[{k}] is {-float(length[k]):.9g} s before "
                          f"START[{k}] (an inverted GTI)")
    order = np.lexsort((start.frac, start.sec))
    rel_start = start[order] - start[order][0]
    rel_stop = stop[order] - start[order][0]
    overlap = rel_start[1:] < rel_stop[:-1]
    if np.any(overlap):
        j = int(np.argmax(overlap))
        a, b = int(order[j]), int(order[j + 1])
        raise FormatError(f"{_where(path, hdu)}: GTI rows {a} and {b} overlap by "
                          f"{float(rel_stop[j] - rel_start[j + 1]):.9g} s (GTIs of one table "
                          "are disjoint intervals)")


def _inside(times: MissionTime, start: MissionTime, stop: MissionTime):
    """times within any [start, stop) interval (exact comparisons on the two-part times)."""
    order = np.lexsort((start.frac, start.sec))
    start, stop = start[order], stop[order]
    x = times.sec.astype(np.float64) - float(start.sec[0]) + times.frac
    a = start.sec.astype(np.float64) - float(start.sec[0]) + start.frac
    b = stop.sec.astype(np.float64) - float(start.sec[0]) + stop.frac
    i = np.searchsorted(a, x, side="right") - 1
    ok = i >= 0
    j = np.clip(i, 0, len(a) - 1)
    return ok & (x < b[j])


def _energies_kev(path, hdu, telescope):
    names = {c.upper(): c for c in hdu.columns.names}
    if "ENERGY" in names:
        col = hdu.columns[names["ENERGY"]]
        unit = (col.unit or "").strip().upper()
        if unit not in ENERGY_UNIT_KEV:
            raise FormatError(f"{_where(path, hdu)}: column ENERGY unit {col.unit!r} not "
                              f"understood (eV, keV, MeV, GeV)")
        return (np.asarray(scalar_column(path, hdu, "ENERGY"), np.float64)
                * ENERGY_UNIT_KEV[unit], None)
    if "PI" in names:
        pi = np.asarray(scalar_column(path, hdu, "PI"))
        scale = PI_KEV_PER_CHANNEL.get(telescope)
        return (pi * scale if scale else None), pi
    return None, None


def _band_mask(path, hdu, telescope, energies_kev, pi, energy_range_kev, pi_range, n):
    mask = np.ones(n, bool)
    if energy_range_kev is not None:
        if energies_kev is None:
            raise FormatError(f"{_where(path, hdu)}: energy cut in keV needs an ENERGY column "
                              f"or a known PI scale; TELESCOP {telescope} has neither "
                              "(cut in PI channels instead)")
        lo, hi = energy_range_kev
        mask &= (energies_kev >= lo) & (energies_kev < hi)
    if pi_range is not None:
        if pi is None:
            raise FormatError(f"{_where(path, hdu)}: PI cut asked for but column PI missing")
        lo, hi = pi_range
        mask &= (pi >= lo) & (pi < hi)
    return mask


def _weights(path, hdu, column):
    names = {c.upper(): c for c in hdu.columns.names}
    if column.upper() not in names:
        raise FormatError(f"{_where(path, hdu)}: weight column {column} missing "
                          f"(columns: {', '.join(hdu.columns.names)})")
    w = np.asarray(scalar_column(path, hdu, column), np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w > 1):
        raise FormatError(f"{_where(path, hdu)}: weight column {column} has values outside "
                          "[0, 1]")
    return w


def open_fits(path: str, what: str):
    """The HDU list of a FITS file (read into memory); a missing or non-FITS file is one clear
    error naming `what` and the path."""
    p = Path(path)
    if p.exists() and not p.is_file():
        raise FormatError(f"{what} {path}: not a regular file (a directory, FIFO or device)")
    if not p.is_file():
        raise InputFileMissing(f"{what} not found: {path}")
    if p.stat().st_size > MAX_FITS_BYTES:
        raise FormatError(f"{what} {path}: {p.stat().st_size} bytes, above the limit "
                          f"{MAX_FITS_BYTES} bytes")
    with warnings.catch_warnings():    # astropy's warnings on a damaged file: the error says it
        warnings.simplefilter("ignore")
        try:
            hdul = fits.open(path, memmap=False)
        except (OSError, ValueError, TypeError, KeyError, IndexError, AttributeError,
                fits.VerifyError) as exc:         # astropy on a damaged primary header
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise FormatError(f"{path}: not a readable FITS file ({first})") from None
        hdu, stage = None, "header"
        try:
            for hdu in hdul:          # every table read now: a truncated file fails here, named
                stage = "data"
                _ = hdu.data
                _ = hdu.name              # EXTNAME parsed now (readers pick tables by name)
                for card in hdu.header.cards:     # every card's value parsed now: a damaged
                    _ = card.value                # card is refused here, by name, not later
                if isinstance(hdu, (fits.BinTableHDU, fits.TableHDU)):
                    # the column cards (TTYPEn, TFORMn, TUNITn) parsed now, not at first use
                    _ = [(c.name, c.format, c.unit) for c in hdu.columns]
                stage = "header"          # the iteration reads the next extension's header
        except (ValueError, OSError, TypeError, IndexError) as exc:
            hdul.close()
            raise FormatError(_cut_message(what, path, hdu, stage, exc)) from None
        except (fits.VerifyError, KeyError, AttributeError, UnicodeError) as exc:   # a damaged card
            try:
                name = hdu.name if hdu is not None else "?"
            except Exception:                 # noqa: BLE001 -- the EXTNAME card itself
                name = "?"
            hdul.close()
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise FormatError(f"{what} {path} [{name}]: damaged FITS header ({first})") from None
    size = p.stat().st_size
    if size % FITS_BLOCK_BYTES:
        # astropy drops a trailing HDU cut inside its header without a word (a GTI table lost:
        # every photon kept); the standard makes every HDU whole 2880-byte blocks
        hdul.close()
        raise FormatError(f"{what} {path}: truncated or damaged FITS file ({size} bytes, not a "
                          f"whole number of {FITS_BLOCK_BYTES}-byte FITS blocks: the last "
                          "extension is cut)")
    return hdul


def _cut_message(what: str, path: str, hdu, stage: str, exc) -> str:
    """Where a FITS file is cut, in the file's own terms (rows its header declares, bytes the
    file has), not astropy's ("cannot reshape array of size 480 into shape (3361,)")."""
    size = Path(path).stat().st_size
    try:
        name = hdu.name if hdu is not None else "PRIMARY"
        h = hdu.header
        start = int(hdu.fileinfo()["datLoc"])
        n_rows, row_bytes = int(h.get("NAXIS2", 0)), int(h.get("NAXIS1", 0))
    except Exception:                     # noqa: BLE001 -- a header too damaged to say more
        name, start, n_rows, row_bytes = "?", -1, 0, 0
    if stage == "data" and row_bytes > 0 and 0 <= start:
        whole = max(size - start, 0) // row_bytes
        return (f"{what} {path} [{name}]: truncated inside this table: its header declares "
                f"{n_rows} rows of {row_bytes} bytes from byte {start}, the file ends at byte "
                f"{size} ({min(whole, n_rows)} whole rows)")
    if stage == "data":
        return f"{what} {path} [{name}]: truncated or damaged FITS data ({exc})"
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return (f"{what} {path}: truncated or damaged after [{name}]: the next extension's header "
            f"is cut at byte {size} ({first})")


# ---- the reader ----------------------------------------------------------------------------------

def read_events(path, energy_range_kev=None, pi_range=None, weight_column=None,
                min_weight=0.0, apply_gti=True) -> EventList:
    """Read an OGIP event file; cuts: GTIs, [lo, hi) keV or PI band, weights >= min_weight."""
    path = str(path)
    with open_fits(path, "event file") as hdul:
        primary = hdul[0]
        hdu = _event_hdu(path, hdul)
        timesys, timeref = time_system(path, hdu, primary)
        times = column_times(path, hdu, primary, "TIME")
        n = len(times.sec)
        telescope = str(_keyword(path, hdu, primary, "TELESCOP", False) or "").strip().upper()
        if telescope.startswith("XMM"):
            telescope = "XMM"
        instrument = str(_keyword(path, hdu, primary, "INSTRUME", False) or "").strip()
        obj = str(_keyword(path, hdu, primary, "OBJECT", False) or "").strip()
        gti_ok, g0, g1 = _gti_mask(path, hdul, primary, hdu, times, apply_gti)
        energies, pi = _energies_kev(path, hdu, telescope)
        band_ok = _band_mask(path, hdu, telescope, energies, pi, energy_range_kev, pi_range, n)
        weights = _weights(path, hdu, weight_column) if weight_column else None
        w_ok = weights >= min_weight if weights is not None else np.ones(n, bool)
    keep = gti_ok & band_ok & w_ok
    rows = np.flatnonzero(keep)
    return EventList(
        path=path, telescope=telescope, instrument=instrument, object_name=obj,
        timesys=timesys, timeref=timeref, times=times[rows], rows=rows,
        energies_kev=None if energies is None else energies[rows],
        pi=None if pi is None else pi[rows],
        weights=None if weights is None else weights[rows],
        gti_start=g0, gti_stop=g1, n_rows=n,
        n_outside_gti=int(np.sum(~gti_ok)), n_outside_band=int(np.sum(gti_ok & ~band_ok)),
        n_below_weight=int(np.sum(gti_ok & band_ok & ~w_ok)))

