"""Planetary ephemeris DE421 (ground side and truth): SSB positions and velocities, TDB, ICRF, SI.

Read with jplephem from the de421.bsp kernel of the skyfield-data package. Vectorised over
epochs. The onboard product (`ephemeris.onboard`) is built from this reader.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from jplephem.spk import SPK

from ephemeris.constants import DAY_S, GM_M3S2
from ephemeris.errors import DataMissing
from ephemeris.timescales import MissionTime, TimeRangeError


class EphemerisDataMissing(DataMissing):
    """The DE421 kernel is not installed."""


# body name -> chain of (center, target) SPK segments from the SSB
BODY_CHAINS = {
    "sun": ((0, 10),),
    "mercury": ((0, 1),),
    "venus": ((0, 2),),
    "emb": ((0, 3),),
    "earth": ((0, 3), (3, 399)),
    "moon": ((0, 3), (3, 301)),
    "mars": ((0, 4),),
    "jupiter": ((0, 5),),
    "saturn": ((0, 6),),
    "uranus": ((0, 7),),
    "neptune": ((0, 8),),
    "pluto": ((0, 9),),
}
BODIES = tuple(b for b in BODY_CHAINS if b != "emb")
# Perturbers of the craft (Earth and Moon separately, not the EMB).
GRAVITY_BODIES = ("sun", "mercury", "venus", "earth", "moon", "mars", "jupiter", "saturn",
                  "uranus", "neptune", "pluto")


def de421_path() -> Path:
    """Path of de421.bsp from the skyfield-data package; a clear error if it is missing."""
    try:
        import skyfield_data  # lazy: a missing package is told as EphemerisDataMissing, on use
    except ImportError as exc:
        raise EphemerisDataMissing(
            "DE421 kernel not found: install the 'skyfield-data' package (pip install skyfield-data),"
            " which ships de421.bsp") from exc
    path = Path(skyfield_data.__file__).parent / "data" / "de421.bsp"
    if not path.is_file():
        raise EphemerisDataMissing(
            f"DE421 kernel not found at {path}: reinstall the 'skyfield-data' package")
    return path


def _as_jd(t):
    """MissionTime or float seconds since J2000 TDB -> (jd1, jd2) arrays."""
    if isinstance(t, MissionTime):
        return t.to_jd()
    s = np.asarray(t, dtype=np.float64)
    days = np.floor(s / DAY_S)
    return 2_451_545.0 + days, (s - days * DAY_S) / DAY_S


class DE421:
    """SSB-centred positions (m) and velocities (m/s) of solar-system bodies from DE421."""

    def __init__(self, path: str | Path | None = None):
        self.path = Path(path) if path is not None else de421_path()
        if not self.path.is_file():
            raise EphemerisDataMissing(f"SPK kernel not found: {self.path}")
        self._kernel = SPK.open(str(self.path))
        seg = self._kernel[0, 10]
        self.start_jd = float(seg.start_jd)
        self.end_jd = float(seg.end_jd)
        self.gm_m3s2 = dict(GM_M3S2)

    def close(self):
        self._kernel.close()

    def _check(self, jd1, jd2):
        jd = np.asarray(jd1) + np.asarray(jd2)
        if np.any(jd < self.start_jd) or np.any(jd > self.end_jd):
            raise TimeRangeError(
                f"epoch JD {float(np.min(jd)):.3f}..{float(np.max(jd)):.3f} (TDB) outside DE421's "
                f"span {self.start_jd:.1f}..{self.end_jd:.1f}")

    def posvel(self, body: str, t):
        """Position (m) and velocity (m/s) of `body` relative to the SSB at TDB epoch(s) `t`.

        `t` is a MissionTime or float seconds since J2000 TDB; result shapes are t.shape + (3,).
        """
        try:
            chain = BODY_CHAINS[body]
        except KeyError:
            raise ValueError(f"unknown body {body!r}; known: {', '.join(BODY_CHAINS)}") from None
        jd1, jd2 = _as_jd(t)
        self._check(jd1, jd2)
        r = 0.0
        v = 0.0
        for center, target in chain:
            p_km, v_kmd = self._kernel[center, target].compute_and_differentiate(jd1, jd2)
            r = r + p_km
            v = v + v_kmd
        r = np.moveaxis(np.asarray(r) * 1e3, 0, -1)
        v = np.moveaxis(np.asarray(v) * (1e3 / DAY_S), 0, -1)
        return r, v

    def position(self, body: str, t):
        return self.posvel(body, t)[0]


@functools.cache
def default_de421() -> DE421:
    """A shared DE421 reader (opened once per process)."""
    return DE421()
