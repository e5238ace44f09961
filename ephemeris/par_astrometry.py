"""Astrometry of a .par file in ICRS: position and proper motion from equatorial (RAJ/DECJ,
PMRA/PMDEC) or ecliptic (ELONG/ELAT or LAMBDA/BETA, PMELONG/PMELAT, ECL) fields, and distance.

Ecliptic coordinates follow TEMPO2/PINT: the ecliptic frame is ICRS rotated about x by the
obliquity named by ECL (default IERS2010, 84381.406"); proper motions are rotated as a vector
(mu_lon cos(lat) along +lon, mu_lat along +lat), which is exact for the linear drift the
flight barycentring applies (`Pulsar.direction_icrf`).

Distance: from the parallax PX (mas) when PX > 0, DIST_KPC only when there is no positive PX,
infinite (no parallax curvature) when neither is given. The timing (`inverse_distance_per_m`)
takes a negative fitted PX as it is, as PINT and TEMPO do (the parallax delay is linear in PX);
a navigation catalogue entry (`distance_m`) refuses it: the flight needs a distance.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ephemeris.constants import JULIAN_YEAR_S, KPC_M
from ephemeris.frames import icrf_unit_vector, sky_basis
from ephemeris.par_keys import ParFileError

ARCSEC_RAD = math.pi / (180.0 * 3600.0)

# obliquity of the ecliptic (arcsec) of each ECL convention of the .par format (TEMPO2/PINT)
OBLIQUITY_ARCSEC = {"IERS2010": 84381.406, "IAU2005": 84381.406, "DEFAULT": 84381.406,
                    "IERS2003": 84381.4059, "IERS1992": 84381.412, "DE403": 84381.412,
                    "IAU1976": 84381.448}


class Astrometry(NamedTuple):
    ra_rad: float
    dec_rad: float
    pmra_cosdec_mas_yr: float
    pmdec_mas_yr: float


def ecliptic_to_icrs_matrix(obliquity_rad: float) -> np.ndarray:
    c, s = math.cos(obliquity_rad), math.sin(obliquity_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def obliquity_rad(par) -> float:
    name = (par.get_str("ECL") or "IERS2010").upper()
    return OBLIQUITY_ARCSEC[name] * ARCSEC_RAD


def equatorial_astrometry(par) -> Astrometry:
    """ICRS position (rad) and proper motion (mas/yr) at POSEPOCH."""
    if "RAJ" in par:
        return Astrometry(par.ra_rad, par.dec_rad, par.get_float("PMRA", 0.0),
                          par.get_float("PMDEC", 0.0))
    lon = math.radians(par.get_float("ELONG"))
    lat = math.radians(par.get_float("ELAT"))
    rot = ecliptic_to_icrs_matrix(obliquity_rad(par))
    n = rot @ icrf_unit_vector(lon, lat)
    ra = math.atan2(n[1], n[0]) % (2.0 * math.pi)
    dec = math.asin(max(-1.0, min(1.0, n[2])))
    e_lon, e_lat = sky_basis(lon, lat)
    drift = rot @ (par.get_float("PMELONG", 0.0) * e_lon + par.get_float("PMELAT", 0.0) * e_lat)
    e_ra, e_dec = sky_basis(ra, dec)
    return Astrometry(ra, dec, float(drift @ e_ra), float(drift @ e_dec))


def inverse_distance_per_m(par) -> float:
    """1/D (1/m) of the parallax delay ((n.r)^2 - r^2) / (2 c D): PX / kpc when PX is non-zero,
    a negative fitted PX too (PINT and TEMPO apply the file's value; the delay is linear in
    PX), else 1 / DIST_KPC, else 0."""
    px_mas = par.get_float("PX", 0.0)
    if px_mas:
        return px_mas / KPC_M
    if "DIST_KPC" in par:
        return 1.0 / (par.get_float("DIST_KPC") * KPC_M)
    return 0.0


def distance_m(par) -> float:
    """Distance (m) of a navigation catalogue entry: 1/PX when PX > 0, else DIST_KPC, else
    infinity. A negative PX (a fit value below its error), which the timing takes as it is
    (`inverse_distance_per_m`), is refused by name here: the flight needs a distance."""
    px_mas = par.get_float("PX", 0.0)
    if px_mas < 0.0:
        raise ParFileError(par.source, par.entry("PX").line, "PX",
                           f"negative parallax {px_mas} mas: a navigation pulsar needs a "
                           "distance (give PX 0 to use DIST_KPC, or no parallax term); the "
                           "timing tools (xnav par, xnav toa) take it as PINT does")
    if px_mas > 0.0:
        return KPC_M / px_mas
    if "DIST_KPC" in par:
        return par.get_float("DIST_KPC") * KPC_M
    return math.inf


def drifted_direction(unit_vector, ra_rad, dec_rad, pm_ra_cosdec_rad_s, pm_dec_rad_s, dt_s):
    """Unit vector(s) after dt_s seconds of linear proper motion from (ra, dec)."""
    e_ra, e_dec = sky_basis(ra_rad, dec_rad)
    drift = pm_ra_cosdec_rad_s * e_ra + pm_dec_rad_s * e_dec
    v = unit_vector + np.asarray(dt_s)[..., None] * drift
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def direction_icrf(par, t) -> np.ndarray:
    """ICRF unit vector(s) SSB -> pulsar at TDB MissionTime(s) t, as `Pulsar.direction_icrf`."""
    astro = equatorial_astrometry(par)
    posepoch = par.get_mjd("POSEPOCH" if "POSEPOCH" in par else "PEPOCH")
    n, f = t.diff_parts(posepoch)
    scale = math.radians(1.0 / 3.6e6) / JULIAN_YEAR_S
    n0 = icrf_unit_vector(astro.ra_rad, astro.dec_rad)
    return drifted_direction(n0, astro.ra_rad, astro.dec_rad, astro.pmra_cosdec_mas_yr * scale,
                             astro.pmdec_mas_yr * scale, n.astype(np.float64) + f)
