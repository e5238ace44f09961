"""DDK: the DD orbit with Kopeikin's orientation terms, as PINT's `DDKmodel` computes them.

The orbit's inclination KIN and longitude of the ascending node KOM (degrees, Damour & Taylor
1992 convention as PINT and TEMPO2: KOM measured from east through north, in the frame of the
file's astrometry, equatorial or ecliptic) make two effects visible (PINT's conventions, term by
term):

- the proper motion (Kopeikin 1996, eq. 8-10; K96, on unless `K96 0`): with
  d_kin = (-mu_long sin KOM + mu_lat cos KOM) (t - T0),
      kin = KIN + d_kin,  a1 += a1 d_kin cot(kin),
      omega += (mu_long cos KOM + mu_lat sin KOM) (t - T0) / sin(kin);
- the annual-orbital parallax (Kopeikin 1995, eq. 15-19), from the observer's position r
  relative to the SSB projected on the sky at the pulsar (Delta_I0 = r . east,
  Delta_J0 = r . north) and the distance d = 1/PX:
      a1 += a1 cot(kin) (Delta_I0 sin KOM - Delta_J0 cos KOM) / d,
      omega -= (Delta_I0 cos KOM + Delta_J0 sin KOM) / (d sin(kin));

and the Shapiro delay takes sin(kin) for SINI (a DDK file gives no SINI). The parallax term
needs the observer: the delay takes its SSB position (`observer_ssb_m`, ICRF metres; None is the
SSB, where the term vanishes, as PINT's for barycentric TOAs). It reaches ~1e-7 lt-s x A1 per AU
for a near pulsar (about 0.1 us for J0437-4715 at 1 AU), so the flight, whose timing model is
evaluated at the SSB, refuses a DDK model for navigation (`ephemeris.pulsars`); the ground tools
(xnav par, xnav toa) pass the observer. Like PINT, a DDK file needs PX > 0 and the proper motion.
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.binary_models import DDBinary
from ephemeris.constants import JULIAN_YEAR_S, KPC_M
from ephemeris.par_astrometry import direction_icrf, ecliptic_to_icrs_matrix, obliquity_rad
from ephemeris.par_keys import ParFileError

MAS_PER_YR_TO_RAD_PER_S = math.radians(1.0 / 3.6e6) / JULIAN_YEAR_S
K96_VALUES = {"1": True, "Y": True, "T": True, "TRUE": True,
              "0": False, "N": False, "F": False, "FALSE": False}


class DDKBinary(DDBinary):
    """DD with KIN, KOM, the K96 proper-motion terms and the annual-orbital parallax."""

    name = "DDK"
    uses_observer = True

    def __init__(self, par):
        if "SINI" in par:
            raise ParFileError(par.source, par.entry("SINI").line, "SINI",
                               "not used by binary model DDK: the inclination is KIN")
        super().__init__(par)
        self.par = par
        px_mas = par.get_float("PX", 0.0)
        if not px_mas > 0.0:
            line = par.entry("PX" if "PX" in par else "BINARY").line
            raise ParFileError(par.source, line, "PX",
                               "binary model DDK needs a positive parallax PX (as PINT): its "
                               "annual-orbital parallax terms scale with 1/distance")
        ecliptic = "ELONG" in par
        names = ("PMELONG", "PMELAT") if ecliptic else ("PMRA", "PMDEC")
        for key in names:
            if key not in par:
                raise ParFileError(par.source, par.entry("BINARY").line, key,
                                   "missing, required by binary model DDK (as PINT: its "
                                   "Kopeikin terms need the proper motion)")
        self.pm_long = par.get_float(names[0]) * MAS_PER_YR_TO_RAD_PER_S
        self.pm_lat = par.get_float(names[1]) * MAS_PER_YR_TO_RAD_PER_S
        self.distance_m = KPC_M / px_mas
        self.kin0 = math.radians(par.get_float("KIN"))
        kom = math.radians(par.get_float("KOM"))
        self.sin_kom, self.cos_kom = math.sin(kom), math.cos(kom)
        flag = (par.get_str("K96", "1") or "1").upper()
        if flag not in K96_VALUES:
            raise ParFileError(par.source, par.entry("K96").line, "K96",
                               f"{par['K96']!r} is not a flag (1/0, Y/N, T/F)")
        self.k96 = K96_VALUES[flag]
        # ICRS -> the astrometry's frame (KOM is measured in it)
        self.to_frame = (ecliptic_to_icrs_matrix(obliquity_rad(par)).T if ecliptic
                         else np.eye(3))

    def _sky_projections(self, t, observer_ssb_m):
        """(Delta_I0, Delta_J0) in m: the observer's position along east and north at the
        pulsar (Kopeikin 1995, eq. 15, 16), in the astrometry's frame."""
        n = np.atleast_2d(direction_icrf(self.par, t)) @ self.to_frame.T
        r = np.atleast_2d(np.asarray(observer_ssb_m, dtype=np.float64)) @ self.to_frame.T
        sin_lat = n[:, 2]
        cos_lat = np.cos(np.arcsin(sin_lat))
        sin_long, cos_long = n[:, 1] / cos_lat, n[:, 0] / cos_lat
        d_i = -r[:, 0] * sin_long + r[:, 1] * cos_long
        d_j = (-r[:, 0] * sin_lat * cos_long - r[:, 1] * sin_lat * sin_long
               + r[:, 2] * cos_lat)
        shape = np.shape(t.sec)
        return d_i.reshape(shape), d_j.reshape(shape)

    def orientation(self, t, tt, a1, omega, observer_ssb_m):
        d_kin = (-self.pm_long * self.sin_kom + self.pm_lat * self.cos_kom) * tt
        kin = self.kin0 + d_kin if self.k96 else self.kin0 + 0.0 * tt
        sin_kin, tan_kin = np.sin(kin), np.tan(kin)
        if self.k96:
            a1 = a1 + a1 * d_kin / tan_kin
            omega = omega + ((self.pm_long * self.cos_kom + self.pm_lat * self.sin_kom) * tt
                             / sin_kin)
        if observer_ssb_m is not None:
            d_i, d_j = self._sky_projections(t, observer_ssb_m)
            a1 = a1 + a1 / tan_kin / self.distance_m * (d_i * self.sin_kom - d_j * self.cos_kom)
            omega = omega - (d_i * self.cos_kom + d_j * self.sin_kom) / (sin_kin * self.distance_m)
        return a1, omega, sin_kin
