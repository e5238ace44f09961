"""ISO 8601 text of TDB epochs (TDB or UTC), through ERFA directly: the text astropy's
`Time(jd1, jd2, format="jd", scale="tdb")` gives as `.isot` (TDB) or `.utc.isot`, the same ERFA
calls in the same order, without importing astropy (~0.3 s) or formatting one dict per epoch
(~12 us an epoch).

The chain is astropy 8's (`Time._set_scale`): TDB -> TT with ERFA's geocentric TDB-TT series
(`dtdb`, its UT argument from the epoch read as TT), TT -> TAI -> UTC, each two-part date
renormalised by `day_frac` (below, astropy's, operation for operation); the calendar text from
`d2dtf`. Leap seconds are ERFA's built-in table, as `ephemeris.offline` makes astropy use.
`tests/test_iso_epochs.py` holds the text to astropy's over centuries and across leap seconds.
"""

from __future__ import annotations

import erfa
import numpy as np

from ephemeris.timescales import MissionTime


def _two_sum(a, b):
    """a + b as (sum, exact rounding error) (Shewchuk 1997; astropy.time.utils.two_sum)."""
    x = a + b
    eb = x - a
    ea = x - eb
    eb = b - eb
    ea = a - ea
    return x, ea + eb


def _day_frac(val1, val2):
    """(whole day, fraction in [-0.5, 0.5]) of val1 + val2: astropy.time.utils.day_frac without
    factor or divisor, the same operations so that the same bits come out."""
    sum12, err12 = _two_sum(val1, val2)
    day = np.round(sum12)
    frac, check = _two_sum(sum12 - day, err12)
    excess = np.where(frac * np.sign(check) != 0.5, np.round(frac), np.round(frac + 2 * check))
    day += excess
    frac = sum12 - day
    frac += err12
    return day, frac


def _tdb_jd(t: MissionTime):
    jd1, jd2 = t.to_jd()
    return _day_frac(np.asarray(jd1, np.float64), np.asarray(jd2, np.float64))


def _tdb_to_utc(jd1, jd2):
    """Two-part TDB Julian date to UTC, as astropy's tdb -> tt -> tai -> utc (geocentric)."""
    ut1, ut2 = erfa.taiutc(*erfa.tttai(jd1, jd2))
    ut = _day_frac(ut1 - 0.5, ut2)[1]
    tt1, tt2 = erfa.tdbtt(jd1, jd2, erfa.dtdb(jd1, jd2, ut, 0.0, 0.0, 0.0))
    return _day_frac(*erfa.taiutc(*erfa.tttai(tt1, tt2)))


def _isot(scale: bytes, precision: int, jd1, jd2):
    """'YYYY-MM-DDThh:mm:ss[.fff]' per epoch (a str for a scalar date, else a list)."""
    iy, im, iday, ihmsf = erfa.d2dtf(scale, precision, jd1, jd2)
    layout = "%04d-%02d-%02dT%02d:%02d:%02d" + (f".%0{precision}d" if precision > 0 else "")
    columns = [np.atleast_1d(np.asarray(c, np.int64)).tolist()
               for c in (iy, im, iday, ihmsf["h"], ihmsf["m"], ihmsf["s"], ihmsf["f"])]
    if precision <= 0:
        columns = columns[:6]
    text = [layout % row for row in zip(*columns)]
    return text[0] if np.ndim(jd1) == 0 else text


def tdb_isot(t: MissionTime, precision: int = 6):
    """TDB calendar text of TDB epochs (OEM epochs): astropy's `.isot` at `precision`."""
    return _isot(b"TDB", precision, *_tdb_jd(t))


def utc_isot(t: MissionTime, precision: int = 3):
    """UTC calendar text of TDB epochs: `ephemeris.timescales.mission_to_utc_iso`'s."""
    return _isot(b"UTC", precision, *_tdb_to_utc(*_tdb_jd(t)))
