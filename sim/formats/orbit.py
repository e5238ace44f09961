"""Spacecraft orbit files for Earth-orbit observers: Earth-centred positions at photon times.

Supported, each by its table name:
- Fermi-LAT FT2 (`SC_DATA`): `SC_POSITION` (m, Earth-centred inertial, taken as GCRS axes) at
  the START time of each 30 s row;
- NICER / RXTE "FPorbit" files (`ORBIT`, `XTE_PE`): columns TIME, X, Y, Z (TUNIT m or km).
Any other file is refused by name. Times go through the same OGIP keyword handling as the event
files (`ogip_events.column_times`), so MJDREF/TIMEZERO/TIMEUNIT/TIMESYS are honoured; the orbit's
TIMESYS must match the events' (both TT for raw Fermi/NICER data).

Positions are interpolated with a not-a-knot cubic spline in time (as PINT does); the error at
30 s sampling of a low-Earth orbit is about 2 cm (5e-11 s of light time). `check_coverage`
refuses events outside the file's span or farther than `max_gap_s` from the nearest sample
(a data gap in the orbit file), naming the first such event.

Every sample must be finite and at a geocentric distance of `EARTH_ORBIT_RADIUS_M` (from the
Earth's surface, WGS84 equatorial radius 6378.137 km less 1 %, to 1.6 million km, beyond the
Sun-Earth L2 point): a file in metres labelled km (or the reverse) is off by 1000 and falls
outside, instead of moving every TOA by tens of sigma without a word.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ephemeris.timescales import MissionTime
from sim.formats import FormatError
from sim.formats.ogip_events import column_times, open_fits, time_system

ORBIT_TABLES = {"SC_DATA": "FT2", "ORBIT": "FPORBIT", "XTE_PE": "FPORBIT"}
LENGTH_UNIT_M = {"M": 1.0, "KM": 1e3}
DEFAULT_MAX_GAP_S = 120.0     # PINT refuses extrapolation beyond 2 minutes likewise
EARTH_ORBIT_RADIUS_M = (6.314e6, 1.6e9)
# no Earth orbiter is faster than the escape speed at the Earth's surface (11.19 km/s); 10 % for
# the Sun's and the Moon's pull far out. A chord between samples is never faster than the orbit.
MAX_CHORD_SPEED_MPS = 11.2e3 * 1.1


@dataclass
class OrbitFile:
    """Earth-centred observer positions from one orbit file."""

    path: str
    kind: str                  # "FT2" or "FPORBIT"
    timesys: str
    times: MissionTime         # sample epochs, seconds since J2000 in `timesys`
    r_gcrs_m: np.ndarray       # (N, 3)
    max_gap_s: float = DEFAULT_MAX_GAP_S

    def __post_init__(self):
        if len(self.times.sec) < 4:
            raise FormatError(f"{self.path}: orbit file has {len(self.times.sec)} usable rows "
                              "(need 4)")
        self._t0 = self.times[0]
        x = self.times - self._t0
        order = np.argsort(x, kind="stable")
        x, r = x[order], self.r_gcrs_m[order]
        keep = np.concatenate([[True], np.diff(x) > 0])      # drop duplicated rows
        self._x, r = x[keep], r[keep]
        if len(self._x) < 4:
            raise FormatError(f"{self.path}: orbit file has {len(self._x)} usable rows (need 4)")
        speed = np.linalg.norm(np.diff(r, axis=0), axis=1) / np.diff(self._x)
        if np.any(speed > MAX_CHORD_SPEED_MPS):
            k = int(np.argmax(speed > MAX_CHORD_SPEED_MPS))
            raise FormatError(f"{self.path}: positions of samples {k}-{k + 1} (in time order) "
                              f"imply {speed[k] / 1e3:.6g} km/s, above "
                              f"{MAX_CHORD_SPEED_MPS / 1e3:.4g} km/s (no Earth orbit is faster "
                              "than the escape speed at the surface, 11.2 km/s): a corrupted row")
        self._spline = CubicSpline(self._x, r, axis=0)

    @property
    def span(self):
        return self._t0 + self._x[0], self._t0 + self._x[-1]

    def check_coverage(self, t: MissionTime, events_path=None) -> None:
        """Refuse epochs outside the orbit's span or in a gap longer than `max_gap_s` (naming
        `events_path`, the file the epochs are from, when given: either file may be wrong)."""
        x = np.atleast_1d(t - self._t0)
        i = np.clip(np.searchsorted(self._x, x), 1, len(self._x) - 1)
        gap = np.minimum(np.abs(self._x[i] - x), np.abs(x - self._x[i - 1]))
        outside = (x < self._x[0] - 1e-9) | (x > self._x[-1] + 1e-9) | (gap > self.max_gap_s)
        if np.any(outside):
            k = int(np.argmax(outside))
            first, last = self.span
            raise FormatError(
                f"{self.path}: orbit does not cover event {k}"
                f"{f' of {events_path}' if events_path else ''} ({outside.sum()} of {len(x)} "
                f"events outside): event at {float(x[k] - self._x[0]):.1f} s from the orbit "
                f"start, orbit span {float(last - first):.1f} s, nearest sample {gap[k]:.1f} s "
                f"away (max {self.max_gap_s:g} s)")

    def position_m(self, t: MissionTime, events_path=None) -> np.ndarray:
        """Earth-centred position (m, GCRS axes) at epochs `t` (same scale as the file)."""
        self.check_coverage(t, events_path)
        return self._spline(np.asarray(t - self._t0))


def read_orbit(path, max_gap_s: float = DEFAULT_MAX_GAP_S) -> OrbitFile:
    """Read a Fermi FT2 or NICER/RXTE FPorbit file."""
    path = str(path)
    with open_fits(path, "orbit file") as hdul:
        primary = hdul[0]
        hdu = next((h for h in hdul[1:] if h.name.upper() in ORBIT_TABLES), None)
        if hdu is None:
            raise FormatError(f"{path}: not an orbit file this reader supports (need table "
                              f"{', '.join(ORBIT_TABLES)}; has {', '.join(h.name for h in hdul)})")
        kind = ORBIT_TABLES[hdu.name.upper()]
        timesys, _ = _orbit_time_system(path, hdu, primary)
        if kind == "FT2":
            times = column_times(path, hdu, primary, "START")
            r = _column(path, hdu, "SC_POSITION", vector=True)
        else:
            times = column_times(path, hdu, primary, "TIME")
            r = np.stack([_column(path, hdu, c) for c in ("X", "Y", "Z")], axis=-1)
    _check_positions(path, hdu.name, r)
    return OrbitFile(path, kind, timesys, times, r, max_gap_s=max_gap_s)


def _check_positions(path, table, r) -> None:
    """Every sample finite and at an Earth-orbit distance (see the module's docstring)."""
    if len(r) == 0:
        raise FormatError(f"{path} [{table}]: orbit table has no rows")
    bad = ~np.all(np.isfinite(r), axis=1)
    if np.any(bad):
        raise FormatError(f"{path} [{table}]: {int(bad.sum())} of {len(r)} positions are not "
                          f"finite (first: row {int(np.argmax(bad))})")
    radius = np.linalg.norm(r, axis=1)
    lo, hi = EARTH_ORBIT_RADIUS_M
    out = (radius < lo) | (radius > hi)
    if np.any(out):
        k = int(np.argmax(out))
        raise FormatError(f"{path} [{table}]: position of row {k} is {radius[k] / 1e3:.6g} km "
                          f"from the geocentre, outside {lo / 1e3:g} .. {hi / 1e3:g} km (an "
                          "Earth orbit; metres labelled km, or km labelled m?)")


def _orbit_time_system(path, hdu, primary):
    return time_system(path, hdu, primary)


def _column(path, hdu, name, vector=False):
    names = {c.upper(): c for c in hdu.columns.names}
    if name not in names:
        raise FormatError(f"{path} [{hdu.name}]: column {name} missing")
    col = hdu.columns[names[name]]
    unit = (col.unit or "m").strip().upper()
    if unit not in LENGTH_UNIT_M:
        raise FormatError(f"{path} [{hdu.name}]: column {name} unit {col.unit!r} not "
                          "understood (m or km)")
    v = np.asarray(hdu.data[names[name]], np.float64) * LENGTH_UNIT_M[unit]
    if vector and (v.ndim != 2 or v.shape[1] != 3):
        raise FormatError(f"{path} [{hdu.name}]: column {name} is not a 3-vector")
    return v
