"""Ground side, without PINT: a geocentric TZR reference TOA moved to the SSB at infinite frequency.

A .par file's TZRMJD at the geocentre (TZRSITE 'coe', '0', 'geo', ...) is a UTC arrival time at
TZRFRQ. The flight-side `TimingModel` reads only SSB references, so the ground converts:

    t_TDB  = TZRMJD (UTC -> TT(TAI) -> TDB, astropy/ERFA, at the geocentre)
    t_SSB  = t_TDB + Roemer + parallax + Sun's Shapiro delay   (flightnav.barycentre.ssb_delay_s,
             Earth and Sun from DE421, pulsar direction with proper motion, distance from PX)
             - DM / (2.41e-4 f^2) s, f = TZRFRQ (1 - n.v_Earth/c)  (PINT's constant and Doppler)

and writes TZRMJD = t_SSB, TZRSITE @, TZRFRQ inf. Planetary Shapiro delays (<= 0.2 us from
Jupiter) are left out, as the flight barycentring leaves them out. Other frequency-dependent
terms (DMX, DM1.., FD, solar wind) are refused: observatory references and those go through
`xnav par convert` (PINT). `benchmarks/parfiles.py` checks the result against PINT.
"""

from __future__ import annotations

import math
from decimal import Decimal

from ephemeris.offline import configure_astropy
from ephemeris.par_astrometry import direction_icrf, inverse_distance_per_m
from ephemeris.parfile import ParFile, ParFileError, mission_to_mjd_decimal
from ephemeris.planets import default_de421
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import _frequency_dependent_terms
from flightnav.barycentre import ssb_delay_s

GEOCENTRE_SITES = ("COE", "0", "GEO", "GEOCENTER", "GEOCENTRE")
DM_CONST_S_MHZ2 = 1.0 / 2.41e-4     # s MHz^2 cm^3 / pc (PINT's DMconst, TEMPO's convention)
C_MPS = 299_792_458.0


def is_geocentre(site: str) -> bool:
    return site.upper() in GEOCENTRE_SITES


def dispersion_delay_s(par: ParFile, doppler: float = 1.0) -> float:
    """DM delay (s) at TZRFRQ seen at the SSB (times `doppler` = 1 - n.v/c, as PINT);
    refuses other frequency-dependent terms by name."""
    freq = par.get_str("TZRFRQ", "inf")
    if freq.lower() == "inf" or not 0.0 < float(freq.replace("D", "E")) < math.inf:
        return 0.0
    others = [k for k in _frequency_dependent_terms(par) if k != "DM"]
    if others:
        raise ParFileError(par.source, par.entry("TZRFRQ").line, "TZRFRQ",
                           f"reference at {freq} MHz moved by {', '.join(others[:4])}: convert it "
                           "with PINT (xnav par convert)")
    f_ssb = float(freq.replace("D", "E")) * doppler
    return par.get_float_any_line("DM", 0.0) * DM_CONST_S_MHZ2 / f_ssb ** 2


def geocentre_tzr_to_ssb(par: ParFile, ephemeris=None) -> ParFile:
    """A copy of `par` with its geocentric TZR reference moved to the SSB (see module)."""
    from astropy.time import Time  # lazy: astropy.time ~0.25 s at import, only here


    configure_astropy()
    site = par["TZRSITE"]
    if not is_geocentre(site):
        raise ParFileError(par.source, par.entry("TZRSITE").line, "TZRSITE",
                           f"site {site!r} is not the geocentre")
    mjd = par.get_decimal("TZRMJD")
    day = int(mjd)
    tdb = Time(float(day), float(mjd - day), format="mjd", scale="utc").tdb
    t = MissionTime.from_jd(tdb.jd1, tdb.jd2)
    eph = ephemeris or default_de421()
    r_earth, v_earth = eph.posvel("earth", t)
    r_sun = eph.position("sun", t)
    n_hat = direction_icrf(par, t)
    delay = float(ssb_delay_s(r_earth, r_sun, n_hat, inverse_distance_per_m(par)))
    doppler = 1.0 - float(n_hat @ v_earth) / C_MPS
    t_ssb = t + (delay - dispersion_delay_s(par, doppler))
    return with_ssb_reference(par, t_ssb, f"SSB reference converted from geocentric TZRMJD "
                              f"{par['TZRMJD']} (UTC) at {par.get_str('TZRFRQ', 'inf')} MHz "
                              f"(DE421, TT(TAI))")


def with_ssb_reference(par, t_ssb, comment: str):
    """A copy of `par` whose TZR reference is the SSB TDB epoch `t_ssb` at infinite frequency."""
    out = par.copy()
    out.set("TZRMJD", mission_to_mjd_decimal(t_ssb).quantize(Decimal("1e-20")), comment=comment)
    out.set("TZRSITE", "@").set("TZRFRQ", "inf")
    return out
