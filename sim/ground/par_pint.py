"""Ground-side .par tools that ask PINT: the TZR conversion, and checks of our models against PINT.

- `convert_tzr(par)`: a TZR reference TOA at an observatory or the geocentre, or at a radio
  frequency that dispersion moves, becomes the SSB infinite-frequency reference the flight-side
  `TimingModel` reads (TZRSITE @, TZRFRQ inf). A geocentric one (with at most a DM delay) is
  converted without PINT (`sim.ground.tzr`); for the others PINT builds the TZR TOA (clock chain,
  site position, DE421, dispersion, ...) and gives its pulse phase, and the converted TZRMJD is
  the SSB time at which our model (without its TZR) has that same phase (Newton steps).
- `compare_ssb_phase(path)`: our SSB phase against PINT's (absolute where the file has a TZR
  reference) at barycentric TDB TOAs over the file's span (START..FINISH, else PEPOCH +- 1 yr),
  the method of `benchmarks/timing_model.py`.
- `compare_astrometry(path)`: our SSB delay for geocentric TOAs (direction with proper motion,
  parallax distance, Sun's Shapiro delay: `flightnav.barycentre.ssb_delay_s`) against PINT's
  geometric + solar Shapiro delay.

PINT runs offline: astropy downloads off, DE421 from the local kernel, no BIPM, GPS or
observatory clock files (TT(TAI)); a converted reference carries that choice (observatory clock
offsets are typically below a few microseconds) and says so in its TZRMJD comment. PINT is used here
(ground side) only, never by `ephemeris` or `flightnav` at run time.
"""

from __future__ import annotations

import io
import warnings
from decimal import Decimal
from pathlib import Path

import numpy as np

from ephemeris.par_astrometry import direction_icrf, inverse_distance_per_m
from ephemeris.par_keys import CATALOGUE
from ephemeris.parfile import ParFile, ParFileError, mission_to_mjd_decimal
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel
from flightnav.barycentre import ssb_delay_s
from sim.ground.tzr import geocentre_tzr_to_ssb, is_geocentre, with_ssb_reference
from sim.truth.pint_offline import setup_pint_offline  # noqa: F401 (re-exported)

N_EPOCHS = 200
DEFAULT_HALF_SPAN_D = 365.25
NEWTON_STEPS = 4



def pint_text(text: str) -> str:
    """The .par text PINT is given: this project's catalogue fields (XFLUX, DIST_KPC, ...) and
    trailing '# comments', which PINT does not read, left out."""
    lines = [ln if ln.lstrip().startswith("#") else ln.partition("#")[0].rstrip()
             for ln in text.splitlines()]
    return "\n".join(ln for ln in lines
                     if not (ln.split() and ln.split()[0].upper() in CATALOGUE)) + "\n"


def pint_model(text: str, source: str = "<par text>"):
    """PINT's model of a .par text (catalogue fields left out); TZR clock files off; a TZRSITE
    PINT does not know offline refused (`source` names the file in the error)."""
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.models import get_model

    # a UNITS TCB file converted to TDB on reading, as ours is (`ephemeris.par_tcb`)
    model = get_model(io.StringIO(pint_text(text)), allow_tcb=True)
    if "TZRSITE" in model.params and model.TZRSITE.value:
        _without_clock_files(model.TZRSITE.value, source)
    return model


def _planets(par: ParFile) -> bool:
    return (par.get_str("PLANET_SHAPIRO", "N") or "N").upper() in ("Y", "1", "T")


def barycentric_toas(mjd_int, mjd_frac, planets=False):
    from astropy.time import Time  # lazy: astropy.time ~0.25 s at import, only here
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.toa import get_TOAs_array

    times = Time(np.asarray(mjd_int, dtype=np.float64), np.asarray(mjd_frac), format="mjd",
                 scale="tdb")
    return get_TOAs_array(times, obs="@", scale="tdb", ephem="de421", include_bipm=False,
                          planets=planets)


def _mission_from_longdouble_mjd(mjd) -> MissionTime:
    whole = np.floor(mjd)
    return MissionTime.from_mjd(np.int64(whole), float(mjd - whole))


def _phase_float(k, f) -> tuple[int, float]:
    return int(np.asarray(k).ravel()[0]), float(np.asarray(f).ravel()[0])


def _known_site(site: str) -> bool:
    """Whether PINT knows `site` (a name or alias) from its own observatory list; an unknown
    one would send astropy to download its site registry (nothing may download)."""
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    import pint.observatory.special_locations  # noqa: F401  (registers @, coe, ... first)
    from pint.observatory import Observatory

    known = Observatory.names_and_aliases()
    site = site.lower()
    return site in known or any(site in (a.lower() for a in aliases)
                                for aliases in known.values())


def _without_clock_files(site: str, source: str = "<par text>") -> None:
    """Offline: no GPS or observatory clock files for `site` (PINT would download them)."""
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.observatory import get_observatory

    if not _known_site(site):
        raise ParFileError(source, None, "TZRSITE", f"site {site!r} is not an observatory PINT "
                           "knows offline (its names and aliases, e.g. gbt, ao, @, coe); an "
                           "unknown one would need a download")
    obs = get_observatory(site)
    if hasattr(obs, "_clock"):
        obs.apply_gps2utc = False
        obs._clock = []


def convert_tzr(par: ParFile, model=None) -> ParFile:
    """A copy of `par` whose TZR reference is at the SSB at infinite frequency: a geocentric
    reference with at most a DM delay without PINT (`sim.ground.tzr`), any other with PINT."""
    if is_geocentre(par["TZRSITE"]):
        try:
            return geocentre_tzr_to_ssb(par)
        except ParFileError as exc:
            if exc.key != "TZRFRQ":
                raise
    return convert_tzr_with_pint(par, model)


def convert_tzr_with_pint(par: ParFile, model=None) -> ParFile:
    """`convert_tzr` by PINT for any site (see module)."""
    setup_pint_offline()
    model = model or pint_model(par.to_text(comments=False), par.source)
    probe = barycentric_toas([int(par.get_float("PEPOCH"))], [0.0], planets=_planets(par))
    tz = model.get_TZR_toa(probe)
    ph = model.phase(tz, abs_phase=False)
    k_pint, f_pint = _phase_float(ph.int.value, ph.frac.value)
    ours = TimingModel(par.copy().remove("TZRMJD").remove("TZRSITE").remove("TZRFRQ"))
    t = _mission_from_longdouble_mjd(model.get_barycentric_toas(tz).value[0])
    for _ in range(NEWTON_STEPS):
        hi, lo = ours._phase_dd(t, with_phoff=False)
        k = float(np.rint(hi))
        d = (k_pint - k) + (f_pint - ((float(hi) - k) + float(lo)))
        t = t + d / float(ours.frequency_hz(t))
        if abs(d) < 1e-13:
            break

    site, freq = par["TZRSITE"], par.get_str("TZRFRQ", "inf")
    return with_ssb_reference(par, t, f"SSB reference converted by PINT from TZRMJD "
                              f"{par['TZRMJD']} site {site} at {freq} MHz (DE421, TT(TAI), no "
                              f"observatory clock file)")


def needs_ground_conversion(exc: ParFileError) -> bool:
    return exc.key in ("TZRSITE", "TZRFRQ") and "convert it on the ground" in exc.reason


def load_for_flight(path, model=None) -> tuple[TimingModel, ParFile, bool]:
    """Our model of a .par file, converting its TZR on the ground when needed.

    Returns (model, the ParFile used, converted?). Raises ParFileError for a refused file."""
    par = ParFile.read(path)
    try:
        return TimingModel(par), par, False
    except ParFileError as exc:
        if not needs_ground_conversion(exc):
            raise
    converted = convert_tzr(par, model)
    return TimingModel(converted), converted, True


def span_epochs(par: ParFile, n: int = N_EPOCHS, seed: int = 11):
    """n TDB epochs (integer MJD, day fraction) over START..FINISH or PEPOCH +- 1 yr."""
    if "START" in par and "FINISH" in par:
        start, end = par.get_float("START"), par.get_float("FINISH")
    else:
        pep = par.get_float("PEPOCH")
        start, end = pep - DEFAULT_HALF_SPAN_D, pep + DEFAULT_HALF_SPAN_D
    rng = np.random.default_rng(seed)
    days = np.sort(rng.uniform(start, end, n))
    whole = np.floor(days)
    return whole.astype(np.int64), days - whole


def compare_ssb_phase(path, n: int = N_EPOCHS) -> dict:
    """Our SSB phase vs PINT's for one .par file; see the module docstring."""
    setup_pint_offline()
    text = Path(path).read_text(encoding="utf-8")
    model = pint_model(text, str(path))
    ours, par, converted = load_for_flight(path, model)
    mjd_int, mjd_frac = span_epochs(par, n)
    toas = barycentric_toas(mjd_int, mjd_frac, planets=_planets(par))
    ph = model.phase(toas, abs_phase=ours.has_absolute_phase)
    k_o, f_o = ours.phase(MissionTime.from_mjd(mjd_int, mjd_frac))
    dphase = (k_o.astype(np.float64) - np.asarray(ph.int.value, dtype=np.float64)) \
        + (f_o - np.asarray(ph.frac.value, dtype=np.float64))
    err_ns = np.abs(dphase) / ours.f0_hz * 1e9
    return {"max_phase_error_ns": float(err_ns.max()), "absolute_phase": ours.has_absolute_phase,
            "tzr_converted_on_ground": converted, "n_epochs": int(n),
            "span_mjd": [float(mjd_int[0]), float(mjd_int[-1] + 1)]}


def compare_astrometry(path, n: int = 50) -> dict:
    """Our SSB delay (flight formula) vs PINT's geometric + solar Shapiro delay, geocentre."""
    setup_pint_offline()
    par = ParFile.read(path)
    toas, pint_delay = pint_geocentre_delay(Path(path).read_text(encoding="utf-8"),
                                            *span_epochs(par, n))
    r = np.asarray(toas.table["ssb_obs_pos"].quantity.to_value("m"))
    r_sun = r + np.asarray(toas.table["obs_sun_pos"].quantity.to_value("m"))
    t = _mission_from_longdouble_array(np.asarray(toas.table["tdbld"]))
    n_hat = direction_icrf(par, t)
    inv_d = inverse_distance_per_m(par)
    ours = np.array([ssb_delay_s(r[i], r_sun[i], n_hat[i], inv_d) for i in range(len(r))])
    err = np.abs(ours + pint_delay)     # ours is t_SSB - t_obs, PINT's the delay subtracted
    return {"max_delay_error_ns": float(err.max() * 1e9), "n_epochs": int(n),
            "max_delay_s": float(np.abs(pint_delay).max())}


def pint_geocentre_delay(text: str, mjd_int, mjd_frac):
    """PINT's geometric (Roemer + parallax) + solar Shapiro delay (s) at geocentric TOAs (UTC
    epochs given as integer MJD + fraction); returns (toas, delay)."""
    from astropy.time import Time  # lazy: astropy.time ~0.25 s at import, only here
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.toa import get_TOAs_array

    model = pint_model(text)
    toas = get_TOAs_array(Time(mjd_int.astype(np.float64), mjd_frac, format="mjd", scale="utc"),
                          obs="geocenter", scale="utc", ephem="de421", include_bipm=False,
                          planets=False)
    comps = model.components
    astro = comps.get("AstrometryEquatorial") or comps.get("AstrometryEcliptic")
    pint_delay = astro.solar_system_geometric_delay(toas).to_value("s")
    if "PLANET_SHAPIRO" in model.params:
        model.PLANET_SHAPIRO.value = False      # the flight formula has the Sun's term only
    if "SolarSystemShapiro" in comps:
        pint_delay = pint_delay + comps["SolarSystemShapiro"].solar_system_shapiro_delay(
            toas).to_value("s")
    return toas, pint_delay


def _mission_from_longdouble_array(mjd) -> MissionTime:
    whole = np.floor(mjd)
    return MissionTime.from_mjd(whole.astype(np.int64), (mjd - whole).astype(np.float64))


# -- probes: how much a feature moves the phase, by PINT alone --------------------------------
FEATURE_TAG = "# feature"


def without_feature(text: str) -> str:
    """A probe's text with its feature lines ('# feature') removed, or replaced by what follows
    '# feature->'."""
    out = []
    for line in text.splitlines():
        body, tag, rest = line.partition(FEATURE_TAG)
        if not tag:
            out.append(line)
        elif rest.startswith("->"):
            out.append(rest[2:].strip())
    return "\n".join(out) + "\n"


def pint_phase(text: str, mjd_int, mjd_frac, planets=False):
    """PINT's phase (absolute when the text has a TZR reference) at barycentric TDB TOAs, in
    cycles as (integer part, fraction) arrays, and F0."""
    model = pint_model(text)
    toas = barycentric_toas(mjd_int, mjd_frac, planets=planets)
    ph = model.phase(toas, abs_phase="AbsPhase" in model.components)
    return (np.asarray(ph.int.value, dtype=np.float64), np.asarray(ph.frac.value, dtype=np.float64),
            float(model.F0.value))


def feature_effect_ns(path, n: int = N_EPOCHS) -> float:
    """How far (ns) ignoring a probe's feature moves PINT's phase (wrapped to +-half a cycle)
    or PINT's geocentric SSB delay, whichever is larger."""
    setup_pint_offline()
    full = Path(path).read_text(encoding="utf-8")
    bare = without_feature(full)
    par = ParFile.parse(full, source=str(path)) if "expect-refused" not in full else None
    mjd_int, mjd_frac = span_epochs(par or ParFile.parse(bare), n)
    k1, f1, f0 = pint_phase(full, mjd_int, mjd_frac)
    k2, f2, _ = pint_phase(bare, mjd_int, mjd_frac)
    d = (k1 - k2) + (f1 - f2)
    phase_ns = float(np.max(np.abs(d - np.rint(d)))) / f0 * 1e9
    _, g1 = pint_geocentre_delay(full, mjd_int, mjd_frac)
    _, g2 = pint_geocentre_delay(bare, mjd_int, mjd_frac)
    return max(phase_ns, float(np.max(np.abs(g1 - g2))) * 1e9)
