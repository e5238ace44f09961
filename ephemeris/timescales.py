"""Time: the mission time type (flight and ground) and TT/TDB/UTC conversions (ground only).

`MissionTime` is TDB held in two parts: whole seconds since J2000.0 TDB (JD 2451545.0) as int64
and the fraction of a second as float64 in [0, 1). The fraction's spacing is about 1e-16 s, so
the type stays precise far below 1 ns over any mission (docs/physics.md section 3). It is
vectorised: `sec` and `frac` are numpy arrays of one shape (0-d for a single epoch).

Within one dwell, offsets from a MissionTime reference epoch may be float64 seconds: over 1e5 s
their spacing is about 1.5e-11 s. Never use float64 seconds since J2000 for photon times or phases.

The ground-side conversions at the bottom use astropy/ERFA and are offline (see `offline`).
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.constants import DAY_S, JD_J2000
from ephemeris.errors import DataError
from ephemeris.offline import configure_astropy


class TimeRangeError(DataError, ValueError):
    """An epoch outside the span a product or conversion supports."""


def _normalise(sec, frac):
    """Carry the whole seconds of `frac` into `sec` so that 0 <= frac < 1."""
    sec = np.asarray(sec, dtype=np.int64)
    frac = np.asarray(frac, dtype=np.float64)
    carry = np.floor(frac)
    frac = frac - carry
    # frac - floor(frac) can round up to exactly 1.0 for tiny negative inputs
    wrap = frac >= 1.0
    frac = np.where(wrap, frac - 1.0, frac)
    sec = sec + carry.astype(np.int64) + wrap.astype(np.int64)
    return sec, frac


# Scalar fast path (the flight cycle's epochs): the same IEEE operations as `_normalise` on Python
# floats, for whole seconds that fit int64 and a fraction whose floor is exact as an integer.
_INT64_MIN, _INT64_MAX = -(1 << 63), (1 << 63) - 1
_FAST_FRAC_LIMIT = 4.0e15          # |frac| below 2**52: floor(frac) and frac - floor exact
_SCALAR_INT = (int, np.integer)
_SCALAR_REAL = (float, int, np.floating, np.integer)


def _normalise_scalar(sec: int, frac: float):
    """`_normalise` of one epoch in Python arithmetic: (int, float) or None when out of range.

    Same results bit for bit: floor is exact; ``frac - floor(frac)`` is the same IEEE
    subtraction; numpy's ``floor(-0.0) = -0.0`` makes ``-0.0 - -0.0 = +0.0`` where Python's
    integer floor would leave -0.0, hence the zero fix; the wrap at 1.0 is the same test."""
    if not -_FAST_FRAC_LIMIT < frac < _FAST_FRAC_LIMIT:        # also False for NaN
        return None
    carry = math.floor(frac)
    frac = frac - carry
    if frac == 0.0:
        frac = 0.0
    if frac >= 1.0:
        frac -= 1.0
        carry += 1
    sec = sec + carry
    if not _INT64_MIN <= sec <= _INT64_MAX:
        return None
    return sec, frac


class MissionTime:
    """TDB epoch(s) as int64 seconds since J2000.0 TDB plus a float64 fraction in [0, 1)."""

    __slots__ = ("sec", "frac")
    __array_priority__ = 1000  # so that ndarray + MissionTime defers to __radd__

    def __init__(self, sec, frac=0.0):
        if isinstance(sec, _SCALAR_INT) and isinstance(frac, _SCALAR_REAL):
            # one epoch: the same normalised parts (and types: an int64 scalar and a 0-d
            # float64 array) without the array round trip
            parts = _normalise_scalar(int(sec), float(frac))
            if parts is not None:
                self.sec = np.int64(parts[0])
                self.frac = np.array(parts[1])
                return
        if not np.all(np.isfinite(frac)):
            raise ValueError("MissionTime: fraction of a second must be finite")
        self.sec, self.frac = _normalise(sec, frac)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_seconds(cls, seconds_since_j2000) -> "MissionTime":
        """From float seconds since J2000 TDB (convenience; only as precise as the float)."""
        s = np.asarray(seconds_since_j2000, dtype=np.float64)
        if not np.all(np.isfinite(s)):
            raise ValueError("MissionTime.from_seconds: non-finite seconds")
        whole = np.floor(s)
        return cls(whole.astype(np.int64), s - whole)

    @classmethod
    def from_jd(cls, jd1, jd2=0.0) -> "MissionTime":
        """From a two-part TDB Julian date (jd1 + jd2), as astropy and ERFA hold it."""
        jd1 = np.asarray(jd1, dtype=np.float64)
        jd2 = np.asarray(jd2, dtype=np.float64)
        # Split both parts into whole days and fractions first so nothing large is multiplied.
        d1 = np.floor(jd1 - JD_J2000)
        f1 = (jd1 - JD_J2000) - d1          # exact for the usual jd1 = integer or half-integer
        d2 = np.floor(jd2)
        f2 = jd2 - d2
        days = (d1 + d2).astype(np.int64)
        fday = f1 + f2
        sec_of_day = fday * DAY_S
        whole = np.floor(sec_of_day)
        return cls(days * 86_400 + whole.astype(np.int64), sec_of_day - whole)

    @classmethod
    def from_mjd(cls, mjd_int, mjd_frac=0.0) -> "MissionTime":
        """From an MJD (TDB) given as an integer day and a day fraction."""
        return cls.from_jd(np.asarray(mjd_int, dtype=np.float64) + 2_400_000.5, mjd_frac)

    # -- views --------------------------------------------------------------------------------
    @property
    def shape(self):
        return self.sec.shape

    def __len__(self):
        return len(self.sec)

    def __getitem__(self, item) -> "MissionTime":
        return MissionTime(self.sec[item], self.frac[item])

    def to_seconds(self) -> np.ndarray:
        """Float seconds since J2000 TDB: for dynamics and ephemerides only (about 30 ns spacing)."""
        return self.sec.astype(np.float64) + self.frac

    def to_jd(self):
        """Two-part TDB Julian date (jd1 whole-ish days, jd2 fraction) for ERFA/jplephem."""
        days = np.floor_divide(self.sec, 86_400)
        rem = self.sec - days * 86_400
        jd1 = JD_J2000 + days.astype(np.float64)
        jd2 = (rem.astype(np.float64) + self.frac) / DAY_S
        return jd1, jd2

    def to_mjd_parts(self):
        """(integer MJD, day fraction) in TDB."""
        jd1, jd2 = self.to_jd()
        mjd1 = jd1 - 2_400_000.5     # jd1 is a whole number, so this is x.5: floor below splits it
        whole = np.floor(mjd1)
        frac = (mjd1 - whole) + jd2
        carry = np.floor(frac)
        return (whole + carry).astype(np.int64), frac - carry

    # -- arithmetic ---------------------------------------------------------------------------
    def __add__(self, seconds) -> "MissionTime":
        if isinstance(seconds, _SCALAR_REAL) and self.frac.ndim == 0 and self.sec.ndim == 0:
            # one epoch plus scalar seconds: the ops below on Python floats (same bits)
            s = float(seconds)
            if -_FAST_FRAC_LIMIT < s < _FAST_FRAC_LIMIT:
                whole = math.floor(s)
                part = s - whole
                if part == 0.0:
                    part = 0.0              # numpy: s - floor(s) is never -0.0
                return MissionTime(int(self.sec) + whole, float(self.frac) + part)
        s = np.asarray(seconds, dtype=np.float64)
        whole = np.floor(s)
        return MissionTime(self.sec + whole.astype(np.int64), self.frac + (s - whole))

    __radd__ = __add__

    def __sub__(self, other):
        """MissionTime - MissionTime -> float64 seconds; MissionTime - seconds -> MissionTime."""
        if isinstance(other, MissionTime):
            if self.sec.ndim == 0 and other.sec.ndim == 0:
                # two epochs: the same IEEE operations on Python scalars (the int64 difference
                # exact, rounded once to float64, plus the fractions' difference), without
                # numpy's per-scalar overhead (~4 us; the photon source takes 5 a cycle)
                return np.float64(float(int(self.sec) - int(other.sec))
                                  + (float(self.frac) - float(other.frac)))
            return (self.sec - other.sec).astype(np.float64) + (self.frac - other.frac)
        return self + (-np.asarray(other, dtype=np.float64))

    def diff_parts(self, other: "MissionTime"):
        """Exact difference self - other as (int64 seconds, float64 fraction in [0,1))."""
        return _normalise(self.sec - other.sec, self.frac - other.frac)

    # Both operands are normalised (0 <= frac < 1), so comparing the parts in order is exact.
    def __lt__(self, other):
        return (self.sec < other.sec) | ((self.sec == other.sec) & (self.frac < other.frac))

    def __le__(self, other):
        return (self.sec < other.sec) | ((self.sec == other.sec) & (self.frac <= other.frac))

    def __gt__(self, other):
        return other.__lt__(self)

    def __ge__(self, other):
        return other.__le__(self)

    def __eq__(self, other):
        if not isinstance(other, MissionTime):
            return NotImplemented
        return (self.sec == other.sec) & (self.frac == other.frac)

    def __hash__(self):
        return hash((self.sec.tobytes(), self.frac.tobytes()))

    def __repr__(self):
        if self.sec.ndim == 0:
            return f"MissionTime(sec={int(self.sec)}, frac={float(self.frac)!r})  # TDB"
        return f"MissionTime(shape={self.sec.shape})  # TDB"

    @staticmethod
    def concatenate(times) -> "MissionTime":
        return MissionTime(np.concatenate([np.atleast_1d(t.sec) for t in times]),
                           np.concatenate([np.atleast_1d(t.frac) for t in times]))


# ---- ground side: conversions through astropy/ERFA (offline) ----------------------------------

def _astropy_time(value, scale: str, fmt: str | None = None):
    configure_astropy()
    # lazy: astropy (~0.2 s) is ground-only; the flight software imports this module for MissionTime
    from astropy.time import Time

    return Time(value, scale=scale, format=fmt)


def utc_to_mission(utc) -> MissionTime:
    """UTC (ISO string(s) or astropy Time) to TDB MissionTime."""
    from astropy.time import Time  # lazy: ground-only, as in _astropy_time

    t = utc if isinstance(utc, Time) else _astropy_time(utc, "utc")
    tdb = t.tdb
    return MissionTime.from_jd(tdb.jd1, tdb.jd2)


def tt_to_mission(tt_jd1, tt_jd2=0.0) -> MissionTime:
    """TT two-part Julian date to TDB MissionTime."""
    t = _astropy_time(np.asarray(tt_jd1), "tt", "jd")
    t = type(t)(np.asarray(tt_jd1), np.asarray(tt_jd2), format="jd", scale="tt")
    tdb = t.tdb
    return MissionTime.from_jd(tdb.jd1, tdb.jd2)


def mission_to_astropy(t: MissionTime):
    """TDB MissionTime to an astropy Time in the TDB scale."""
    jd1, jd2 = t.to_jd()
    return _astropy_time(jd1, "tdb", "jd").__class__(jd1, jd2, format="jd", scale="tdb")


def mission_to_utc_iso(t: MissionTime, precision: int = 3):
    """TDB MissionTime to UTC ISO string(s)."""
    at = mission_to_astropy(t).utc
    at.precision = precision
    return at.isot


def mission_to_tt_jd(t: MissionTime):
    """TDB MissionTime to a TT two-part Julian date."""
    tt = mission_to_astropy(t).tt
    return tt.jd1, tt.jd2
