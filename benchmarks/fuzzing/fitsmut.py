"""Seeded mutations of FITS tables (header keywords, column values and units, rows, bytes) and
astropy's own reading of OGIP times, the oracle of the event and orbit readers.

The oracle's reading: t = MJDREF + TIMEZERO + TIME with MJDREF from MJDREFI + MJDREFF (else
MJDREF) as astropy.io.fits gives the keywords, TIMEUNIT converted by astropy.units (default s,
read case-blind), TIMESYS as astropy.time's scale, and the sum formed by astropy.time
(`Time + TimeDelta`); returned as seconds since J2000.0 (JD 2451545.0) of that scale.
"""

from __future__ import annotations

import io
import warnings

import numpy as np
from astropy import units as u
from astropy.io import fits
from astropy.time import Time, TimeDelta

KEY_VALUES = {
    "MJDREFI": [0, -1, 51910, 56658, 1e300, float("nan"), 10**12, 2**63, 99999, "x", 51910.5],
    "MJDREFF": [0.0, 0.5, 1.0, -1.0, 7.428703703703703e-4, float("nan"), 1e300, "x", 10.0],
    "MJDREF": [51910.00074287037, 0.0, -1e9, float("nan"), 1e300, "y"],
    "TIMEZERO": [0.0, 1.0, -1.0, 1e9, -1e9, 1e300, float("nan"), float("inf"), "z", 86400.5],
    "TIMEUNIT": ["s", "d", "ms", "min", "h", "", "S", "D", "sec", "yr", 1],
    "TIMESYS": ["TT", "TDB", "UTC", "TAI", "GPS", "tt", "", "TCB", 0],
    "TIMEREF": ["LOCAL", "GEOCENTRIC", "SOLARSYSTEM", "HELIOCENTRIC", "", "local"],
    "TELESCOP": ["NICER", "XMM", "GLAST", "", "RXTE"],
    "TUNIT1": ["s", "d", "m", "km", "", "cm"],
}
VALUE_EXTREMES = [np.nan, np.inf, -np.inf, 1e300, -1e300, 0.0, -1.0, 1e10, 1e-300]
SENTINEL = 1.234567e77


def _replace_card_value(raw: bytes, key: str, text: str) -> bytes:
    """The value field of every `key` card holding SENTINEL rewritten as `text` (e.g. nan)."""
    b = bytearray(raw)
    start = 0
    prefix = f"{key:<8}= ".encode()
    while True:
        i = b.find(prefix, start)
        if i < 0 or i % 80:
            if i < 0:
                return bytes(b)
            start = i + 1
            continue
        field = bytes(b[i + 10:i + 30]).decode("ascii", "replace")
        try:
            is_sentinel = float(field.split("/")[0]) == SENTINEL
        except ValueError:
            is_sentinel = False
        if is_sentinel:
            b[i + 10:i + 30] = text.upper().rjust(20).encode()
        start = i + 80


def hdul_from_bytes(raw: bytes) -> fits.HDUList:
    return fits.open(io.BytesIO(raw), memmap=False)


def to_bytes(hdul: fits.HDUList, checksum: bool = False) -> bytes:
    """The file's bytes; `checksum` writes fresh DATASUM/CHECKSUM cards (a resealed file)."""
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hdul.writeto(buf, output_verify="silentfix", checksum=checksum)
    return buf.getvalue()


def events_with_gti_around(src: fits.HDUList, data) -> bytes:
    """The bytes of `src` (an open event file) cut to the EVENTS rows `data`, with its primary
    header and the GTIs within 1e4 s of those events."""
    t0, t1 = float(data["TIME"].min()), float(data["TIME"].max())
    gti = src["GTI"]
    keep = (gti.data["STOP"] >= t0 - 1e4) & (gti.data["START"] <= t1 + 1e4)
    return to_bytes(fits.HDUList([fits.PrimaryHDU(header=src[0].header),
                                  fits.BinTableHDU(data, header=src["EVENTS"].header,
                                                   name="EVENTS"),
                                  fits.BinTableHDU(gti.data[keep], header=gti.header,
                                                   name="GTI")]))


def mutate_table_file(raw: bytes, rng, table_names, column_names) -> tuple[bytes, str]:
    """One mutation of a FITS file's tables: (new bytes, description)."""
    op = int(rng.integers(8))
    if op == 0:                                          # bytes: truncate or flip
        b = bytearray(raw)
        if rng.random() < 0.5:
            cut = int(rng.integers(len(b)))
            return bytes(b[:cut]), f"truncated at byte {cut}"
        i = int(rng.integers(len(b)))
        b[i] ^= 1 << int(rng.integers(8))
        return bytes(b), f"bit flip at byte {i}"
    hdul = hdul_from_bytes(raw)
    tables = [h for h in hdul[1:] if h.name.upper() in table_names or h.name.upper().startswith(
        ("GTI", "STDGTI"))]
    h = tables[int(rng.integers(len(tables)))] if tables else hdul[0]
    where = [hdul[0], h][int(rng.integers(2))]
    if op in (1, 2, 3):                                  # a time keyword set or removed
        key = list(KEY_VALUES)[int(rng.integers(len(KEY_VALUES)))]
        if rng.random() < 0.2:
            where.header.remove(key, ignore_missing=True, remove_all=True)
            what = f"{key} removed from [{where.name}]"
        else:
            choices = KEY_VALUES[key]
            value = choices[int(rng.integers(len(choices)))]
            what = f"[{where.name}] {key} = {value!r}"
            if isinstance(value, float) and not np.isfinite(value):
                # astropy refuses to write NaN/inf cards: a sentinel, replaced in the bytes
                where.header[key] = SENTINEL
                return _replace_card_value(to_bytes(hdul), key, repr(value)), what
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                where.header[key] = value
    elif op in (4, 5) and h.data is not None and len(h.data):     # a column value
        cols = [c for c in h.columns.names if c.upper() in column_names] or list(h.columns.names)
        col = cols[int(rng.integers(len(cols)))]
        row = int(rng.integers(len(h.data)))
        data = h.data[col]
        value = VALUE_EXTREMES[int(rng.integers(len(VALUE_EXTREMES)))] if rng.random() < 0.6 \
            else float(np.ravel(data[row])[0]) * float(rng.choice([1e3, 1e-3, -1, 1.5, 0.999]))
        try:
            if np.ndim(data[row]) == 0:
                data[row] = value
            else:
                data[row][int(rng.integers(np.size(data[row])))] = value
        except (ValueError, OverflowError, TypeError):
            pass
        what = f"[{h.name}] {col}[{row}] = {value!r}"
    elif op == 6 and h.data is not None:                 # rows: emptied, reversed, duplicated
        kind = int(rng.integers(3))
        rows = np.arange(len(h.data))
        pick = rows[:0] if kind == 0 else rows[::-1] if kind == 1 else np.concatenate([rows, rows[:3]])
        new = fits.BinTableHDU(h.data[pick], header=h.header, name=h.name)
        hdul[hdul.index_of(h.name)] = new
        what = f"[{h.name}] rows {('emptied', 'reversed', 'duplicated')[kind]}"
    else:                                                # a column's unit
        cols = list(h.columns.names) if hasattr(h, "columns") else []
        if not cols:
            return raw, "unchanged"
        i = int(rng.integers(len(cols)))
        unit = ["s", "d", "m", "km", "", "cm", "keV", "eV", "MeV", "junk"][int(rng.integers(10))]
        h.header[f"TUNIT{i + 1}"] = unit
        what = f"[{h.name}] {cols[i]} unit = {unit!r}"
    return to_bytes(hdul), what


def astropy_times(hdu, primary, column: str):
    """The column's times as an astropy `Time` in the file's TIMESYS (two doubles: ps-exact),
    by astropy (see module), or raises where astropy cannot interpret the header."""
    def key(name, default=None):
        for h in (hdu.header, primary.header):
            if name in h:
                return h[name]
        return default

    scale = str(key("TIMESYS")).strip().lower()
    # lower case: OGIP files in the wild write 'S' and 'D' for seconds and days
    unit = u.Unit(str(key("TIMEUNIT", "s")).strip().lower() or "s")
    to_s = float((1 * unit).to_value(u.s))
    if key("MJDREFI") is not None and key("MJDREFF") is not None:
        ref = Time(float(key("MJDREFI")), float(key("MJDREFF")), format="mjd", scale=scale)
    else:
        ref = Time(float(key("MJDREF")), format="mjd", scale=scale)
    tz = float(key("TIMEZERO", 0.0)) * to_s
    t = np.asarray(hdu.data[column], np.float64) * to_s
    if not (np.all(np.isfinite(t)) and np.isfinite(tz) and np.isfinite(ref.jd1 + ref.jd2)):
        raise ValueError("non-finite time")
    return ref + TimeDelta(tz, format="sec") + TimeDelta(t, format="sec")


def astropy_seconds(hdu, primary, column: str):
    """Seconds since J2000.0 of TIMESYS, by astropy (see module), or raises where astropy cannot
    interpret the header (the reader should then have refused it too)."""
    got = astropy_times(hdu, primary, column)
    j2000 = Time(2451545.0, format="jd", scale=got.scale)
    return np.asarray((got - j2000).sec, np.float64)


def mission_seconds(times) -> np.ndarray:
    return times.sec.astype(np.float64) + np.asarray(times.frac, np.float64)
