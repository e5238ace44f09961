"""The pulsar catalogue: the ten pulsars of the paper's Table 1.

Each pulsar is a TEMPO-style .par file (ephemeris/data/pulsars/<name>.par: astrometry, spin,
binary orbit, and the X-ray/navigation fields XFLUX, XPULSEDFRAC, XDUTY, XWIDTH_MS, POSERR_MAS,
TYPE, SIGMAZ, DIST_KPC) plus a pulse-profile template (ephemeris/data/profiles/<name>.prof).
Where every number came from is in ephemeris/data/SOURCES.md and in each line's comment.

`load_catalogue()` returns {name: Pulsar}. Directions are ICRF unit vectors from the SSB at
POSEPOCH (a .par file may give them in ecliptic coordinates, see `ephemeris.par_astrometry`);
`Pulsar.direction_icrf(t)` applies the proper motion. The distance comes from the parallax PX
when PX > 0, from DIST_KPC only otherwise. Ecliptic J2000 longitude and
latitude (for comparison with the paper) use the IAU 1976 obliquity rotation of the ICRF vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ephemeris.constants import DAY_S, JULIAN_YEAR_S, KPC_M
from ephemeris.errors import DataMissing, InputKeyError
from ephemeris.frames import (ecliptic_to_icrf, icrf_to_ecliptic,  # noqa: F401 (re-exported)
                              icrf_unit_vector, sky_basis)
from ephemeris.par_astrometry import distance_m, drifted_direction, equatorial_astrometry
from ephemeris.parfile import ParFile, ParFileError
from ephemeris.profiles import PulseProfile
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel

DATA_DIR = Path(__file__).parent / "data"
PAR_DIR = DATA_DIR / "pulsars"
PROFILE_DIR = DATA_DIR / "profiles"

# Order of the paper's Table 1.
PULSAR_NAMES = ("B1937+21", "B0531+21", "B1821-24", "J0218+4232", "J0205+6449",
                "J0437-4715", "B0540-69", "J1012+5307", "J0030+0451", "B1509-58")
CATALOGUE_KEYS = ("TYPE", "DIST_KPC", "XFLUX", "XPULSEDFRAC", "XDUTY", "XWIDTH_MS",
                  "POSERR_MAS", "SIGMAZ")
MAS_RAD = math.radians(1.0 / 3.6e6)

# Red timing noise of young ("fd") pulsars: prediction error growing like age^1.5, the law of
# a random walk in spin frequency (Boynton et al. 1972 for the Crab). Reference age 3 days, where
# SIGMAZ * age gives the error (Crab: 3.9e-11 * 3 d = 10 us, see SOURCES.md for its origin).
RED_NOISE_REF_AGE_S = 3.0 * DAY_S
RED_NOISE_EXPONENT = 1.5
# Glitches ([PM] in ephemeris/data/SOURCES.md): the Crab about 0.5 per year, fractional size
# 1.7e-9 .. 4.8e-7.
GLITCH_RATE_PER_YEAR = {"B0531+21": 0.5}


def ecliptic_lon_lat_deg(v) -> tuple[float, float]:
    e = icrf_to_ecliptic(v)
    lon = math.degrees(math.atan2(e[1], e[0])) % 360.0
    lat = math.degrees(math.asin(max(-1.0, min(1.0, e[2] / np.linalg.norm(e)))))
    return lon, lat


@dataclass(frozen=True, eq=False)
class Pulsar:
    """One catalogue pulsar (SI units unless the name says otherwise)."""

    name: str
    kind: str                       # 'ms' (millisecond) or 'fd' (field, young)
    par: ParFile
    unit_vector_icrf: np.ndarray    # (3,), SSB -> pulsar at POSEPOCH
    distance_m: float
    period_s: float                 # 1 / F0 at PEPOCH
    f0_hz: float
    flux_ph_cm2_s: float            # X-ray photon flux, 2-10 keV (pulsed + unpulsed)
    pulsed_fraction: float
    duty_cycle: float               # pulse width / period
    width_s: float
    pos_err_mas: float              # astrometric position error (paper Table 1)
    sigma_z: float                  # timing stability (see timing_model_error_s)
    profile: PulseProfile
    timing_model: TimingModel
    ecl_lon_deg: float
    ecl_lat_deg: float
    ra_rad: float
    dec_rad: float
    posepoch: MissionTime
    pm_ra_cosdec_rad_s: float
    pm_dec_rad_s: float

    @property
    def distance_kpc(self) -> float:
        return self.distance_m / KPC_M

    @property
    def is_binary(self) -> bool:
        return self.timing_model.binary is not None

    def direction_icrf(self, t) -> np.ndarray:
        """Unit vector(s) to the pulsar at TDB epoch(s) t (MissionTime or float s since J2000),
        with linear proper motion from POSEPOCH; shape t.shape + (3,)."""
        if isinstance(t, MissionTime):
            n, f = t.diff_parts(self.posepoch)
            dt = n.astype(np.float64) + f
        else:
            dt = np.asarray(t, dtype=np.float64) - self.posepoch.to_seconds()
        return drifted_direction(self.unit_vector_icrf, self.ra_rad, self.dec_rad,
                                 self.pm_ra_cosdec_rad_s, self.pm_dec_rad_s, dt)

    def summary(self) -> dict:
        """The `xnav catalog --json` record."""
        return {
            "name": self.name,
            "type": self.kind,
            "period_s": self.period_s,
            "ecl_lon_deg": self.ecl_lon_deg,
            "ecl_lat_deg": self.ecl_lat_deg,
            "unit_vector_icrf": [float(x) for x in self.unit_vector_icrf],
            "distance_kpc": self.par.get_float("DIST_KPC"),
            "flux_ph_cm2_s": self.flux_ph_cm2_s,
            "pulsed_fraction": self.pulsed_fraction,
            "duty_cycle": self.duty_cycle,
            "pos_err_mas": self.pos_err_mas,
        }

    def __repr__(self):
        return (f"Pulsar({self.name}, {self.kind}, P={self.period_s:.6g} s, "
                f"lon={self.ecl_lon_deg:.2f} lat={self.ecl_lat_deg:.2f} deg)")


def pulsar_from_files(par_path, profile_path) -> Pulsar:
    """Build a Pulsar from its .par file and profile template."""
    par = ParFile.read(par_path)
    for key in CATALOGUE_KEYS:
        if key not in par and not (key == "DIST_KPC" and par.get_float("PX", 0.0) > 0.0):
            raise ParFileError(par.source, None, key, "missing catalogue field")
    astro = equatorial_astrometry(par)
    ra, dec = astro.ra_rad, astro.dec_rad
    n0 = icrf_unit_vector(ra, dec)
    lon, lat = ecliptic_lon_lat_deg(n0)
    f0 = par.get_float("F0")
    period = 1.0 / f0
    duty = par.get_float("XDUTY")
    pf = par.get_float("XPULSEDFRAC")
    if not 0.0 < pf <= 1.0:
        raise ParFileError(par.source, par.entry("XPULSEDFRAC").line, "XPULSEDFRAC",
                           f"pulsed fraction {pf} outside (0, 1]")
    if not 0.0 < duty < 1.0:
        raise ParFileError(par.source, par.entry("XDUTY").line, "XDUTY",
                           f"duty cycle {duty} outside (0, 1)")
    pm_scale = MAS_RAD / JULIAN_YEAR_S
    if par.binary_model == "DDK":
        # the flight evaluates the timing model at the SSB: DDK's annual-orbital parallax
        # (~0.1 us at 1 AU for J0437-4715) would be left out without a word
        raise ParFileError(par.source, par.entry("BINARY").line, "BINARY",
                           "binary model DDK: its annual-orbital parallax depends on the "
                           "observer's position, which the flight's SSB timing model does not "
                           "take; a navigation pulsar needs ELL1, ELL1H, DD or BT (xnav par and "
                           "xnav toa time DDK files)")
    return Pulsar(
        name=par.name,
        kind=par["TYPE"],
        par=par,
        unit_vector_icrf=n0,
        distance_m=distance_m(par),
        period_s=period,
        f0_hz=f0,
        flux_ph_cm2_s=par.get_float("XFLUX"),
        pulsed_fraction=pf,
        duty_cycle=duty,
        width_s=par.get_float("XWIDTH_MS") * 1e-3,
        pos_err_mas=par.get_float("POSERR_MAS"),
        sigma_z=par.get_float("SIGMAZ"),
        profile=PulseProfile.read(profile_path),
        timing_model=TimingModel(par),
        ecl_lon_deg=lon,
        ecl_lat_deg=lat,
        ra_rad=ra,
        dec_rad=dec,
        posepoch=par.get_mjd("POSEPOCH") if "POSEPOCH" in par else par.get_mjd("PEPOCH"),
        pm_ra_cosdec_rad_s=astro.pmra_cosdec_mas_yr * pm_scale,
        pm_dec_rad_s=astro.pmdec_mas_yr * pm_scale,
    )


@lru_cache(maxsize=1)
def _load_all() -> tuple:
    pulsars = []
    for name in PULSAR_NAMES:
        par_path = PAR_DIR / f"{name}.par"
        prof_path = PROFILE_DIR / f"{name}.prof"
        if not par_path.is_file():
            raise DataMissing(f"pulsar catalogue file missing: {par_path} "
                              "(part of the xnav package data; reinstall the package)")
        psr = pulsar_from_files(par_path, prof_path)
        if psr.name != name:
            raise ParFileError(str(par_path), None, "PSR",
                               f"name {psr.name!r} does not match the file name {name!r}")
        pulsars.append(psr)
    return tuple(pulsars)


def load_catalogue() -> dict:
    """{name: Pulsar} for the ten pulsars, in the order of the paper's Table 1."""
    return {p.name: p for p in _load_all()}


def get_pulsar(name: str) -> Pulsar:
    cat = load_catalogue()
    try:
        return cat[name]
    except KeyError:
        raise InputKeyError(f"unknown pulsar {name!r}; known: {', '.join(cat)}") from None


def timing_model_error_s(pulsar: Pulsar, age_s):
    """1-sigma prediction error (s) of a timing model `age_s` seconds after its fit.

    Millisecond pulsars: sigma_z * age (a rule of thumb; docs/physics.md section 11). Young 'fd'
    pulsars (the Crab and the stand-ins): red noise growing like age^1.5 (random walk in
    frequency), scaled so that the error at 3 days is SIGMAZ * 3 d (Crab: 10 us, inferred from
    the paper, see SOURCES.md).
    Glitches are not in this Gaussian figure: they are rare large events for the timing-model
    manager to detect; `glitch_drift_s` gives their size.
    """
    age = np.abs(np.asarray(age_s, dtype=np.float64))
    if pulsar.kind == "ms":
        return pulsar.sigma_z * age
    ref = RED_NOISE_REF_AGE_S
    return pulsar.sigma_z * ref * (age / ref) ** RED_NOISE_EXPONENT


def glitch_drift_s(fractional_size: float, age_s):
    """Timing drift (s) accumulated `age_s` after an unmodelled glitch of size dF/F."""
    return fractional_size * np.asarray(age_s, dtype=np.float64)
