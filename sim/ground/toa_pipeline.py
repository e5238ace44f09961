"""Ground-side TOA pipeline on real event files: events -> SSB TDB -> phases -> TOAs per span.

1. Times: TIMEREF SOLARSYSTEM events are already TDB at the SSB. GEOCENTRIC TT events become
   geocentric TDB (astropy/ERFA); LOCAL TT events need an orbit file and get the observer term
   (`ephemeris.timescales.tt_to_mission_at_observer`, v_E . r / c^2, about 2 us in LEO).
2. Barycentre: observer = Earth (DE421) + orbit position (LOCAL) or Earth (GEOCENTRIC);
   delay = Roemer n.r/c + parallax ((n.r)^2 - r^2)/(2 c D) (PX) + solar Shapiro
   2 T_sun ln((|s| + n.s)/AU), plus Venus/Jupiter/Saturn/Uranus/Neptune if PLANET_SHAPIRO Y
   (PINT's planet set). n includes the proper motion from POSEPOCH. Infinite frequency: no DM.
3. Phases with the project's timing model (`ephemeris.parfile` + `ephemeris.timing_model`).
4. TOAs per span with the flight estimator (`flightnav.toa.ToaEstimator.estimate_phases`), or,
   for weighted photons, `sim.ground.weighted_toa.estimate_weighted`. Each TOA: the SSB TDB
   epoch where the model phase equals the fitted template offset, sigma, H-test and the
   template-mismatch chi-square of the folded counts against the fitted template.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal

import numpy as np

from ephemeris.constants import AU_M, C_MPS, GM_M3S2
from ephemeris.observer_time import tt_to_mission_at_observer
from ephemeris.par_astrometry import direction_icrf
from ephemeris.parfile import ParFile, ParFileError, mission_to_mjd_decimal
from ephemeris.planets import default_de421
from ephemeris.timescales import MissionTime, tt_to_mission
from ephemeris.timing_model import TimingModel, tzr_reference
from flightnav.status import ToaStatus, names
from flightnav.toa import ToaEstimator
from sim.formats import FormatError
from sim.formats.ogip_events import EventList
from sim.ground.par_pint import convert_tzr, needs_ground_conversion
from sim.ground.weighted_toa import estimate_weighted

PLANET_SHAPIRO_BODIES = ("venus", "jupiter", "saturn", "uranus", "neptune")
MAS_RAD = math.radians(1.0 / 3.6e6)
MISMATCH_MAX_BINS = 32


@dataclass
class PhotonPhases:
    """Per-photon products of steps 1-3."""

    events: EventList
    ssb_tdb: MissionTime
    phase_int: np.ndarray
    phase_frac: np.ndarray       # [-0.5, 0.5)
    model: TimingModel


def pulsar_direction(par: ParFile, t: MissionTime) -> np.ndarray:
    """Unit vector(s) SSB -> pulsar (ICRF) with linear proper motion from POSEPOCH, from
    equatorial or ecliptic fields alike (`ephemeris.par_astrometry`: PMELONG/PMELAT rotated to
    ICRS as TEMPO2 and PINT do; reading only PMRA/PMDEC put ecliptic pars 0.2 ms off)."""
    return direction_icrf(par, t)


def ssb_delay_s(par: ParFile, t_obs: MissionTime, r_obs_m, eph) -> np.ndarray:
    """t_SSB - t_observer (s) for SSB observer positions r_obs_m at observer TDB t_obs."""
    n = pulsar_direction(par, t_obs)
    r = np.asarray(r_obs_m)
    nr = np.sum(r * n, axis=-1)
    delay = nr / C_MPS
    px_mas = par.get_float("PX", 0.0)
    if px_mas:
        inv_d = px_mas * MAS_RAD / AU_M
        delay = delay + (nr * nr - np.sum(r * r, axis=-1)) * (0.5 * inv_d / C_MPS)
    bodies = ("sun",) + (PLANET_SHAPIRO_BODIES if str(par.get_str("PLANET_SHAPIRO", "N"))
                         .upper().startswith("Y") else ())
    for body in bodies:
        s = r - eph.position(body, t_obs)
        s_norm = np.linalg.norm(s, axis=-1)
        t_body = GM_M3S2[body] / C_MPS**3
        delay = delay + 2.0 * t_body * np.log((s_norm + np.sum(s * n, axis=-1)) / AU_M)
    return delay


def barycentre(events: EventList, par: ParFile, orbit=None, ephemeris=None,
               with_observer: bool = False):
    """SSB TDB of each photon (steps 1-2); with_observer: (times, the observer's SSB positions
    in m, None for barycentred events) for a model that needs them (DDK)."""
    if events.timeref == "SOLARSYSTEM":
        return (events.times, None) if with_observer else events.times
    eph = ephemeris if ephemeris is not None else default_de421()
    jd1, jd2 = events.times.to_jd()
    if events.timeref == "LOCAL":
        if orbit is None:
            raise FormatError(f"{events.path}: TIMEREF LOCAL (times at the spacecraft) needs "
                              "an orbit file (--orbit) for the observer position")
        if orbit.timesys != events.timesys:
            raise FormatError(f"{orbit.path}: orbit TIMESYS {orbit.timesys} differs from the "
                              f"events' {events.timesys} ({events.path})")
        r_geo = orbit.position_m(events.times, events.path)
        t_obs = (tt_to_mission_at_observer(jd1, jd2, r_geo, eph) if events.timesys == "TT"
                 else events.times)
    else:
        r_geo = np.zeros(events.times.shape + (3,))
        t_obs = tt_to_mission(jd1, jd2) if events.timesys == "TT" else events.times
    r_obs = eph.position("earth", t_obs) + r_geo
    t_ssb = t_obs + ssb_delay_s(par, t_obs, r_obs, eph)
    return (t_ssb, r_obs) if with_observer else t_ssb


def ground_reference(par: ParFile) -> ParFile:
    """`par` with its TZR reference at the SSB (infinite frequency), converted here on the ground
    (with PINT for observatory sites) when the file gives it elsewhere: the phases are then the
    file's absolute phases, as PINT's are with its AbsPhase component."""
    if "TZRMJD" not in par:
        return par
    try:
        tzr_reference(par)     # a reference the flight model reads as it is: nothing to do
    except ParFileError as exc:
        if not needs_ground_conversion(exc):
            raise
        return convert_tzr(par)   # an observatory, or the SSB at a dispersed radio frequency
    return par


def photon_phases(events: EventList, par_path, orbit=None, ephemeris=None) -> PhotonPhases:
    par = ground_reference(ParFile.read(par_path))
    model = TimingModel(par)
    t, r_obs = barycentre(events, par, orbit, ephemeris, with_observer=True)
    k, f = model.phase(t, observer_ssb_m=r_obs)     # the observer matters to DDK only
    return PhotonPhases(events, t, k, f, model)


# ---- TOAs ----------------------------------------------------------------------------------------

def template_mismatch(template, phases, weights, theta, alpha, n_bins=None) -> dict:
    """Chi-square of the folded (weighted) counts against the fitted template.

    Expected content of bin j: sum_i w_i p_ij, p_ij = (1 - a w_i)/M + a w_i F_j, F_j the
    template's share of bin j after the shift theta; variance sum_i w_i^2 p_ij (Poisson).
    Unweighted photons are w_i = 1. dof = M - 2 (theta and a were fitted)."""
    # lazy: scipy.stats ~0.9 s at import; the closed loop does not need it
    from scipy.stats import chi2

    ph = np.asarray(phases, np.float64)
    w = np.ones_like(ph) if weights is None else np.asarray(weights, np.float64)
    m = n_bins or int(np.clip(ph.size // 10, 4, MISMATCH_MAX_BINS))
    sub = 64
    grid = (np.arange(m * sub) + 0.5) / (m * sub)
    share = template.evaluate(grid - theta).reshape(m, sub).mean(axis=1) / m
    share = share / share.sum()
    idx = np.minimum(((ph - np.floor(ph)) * m).astype(np.int64), m - 1)
    observed = np.bincount(idx, weights=w, minlength=m)
    aw = alpha * w
    base = np.sum(w * (1.0 - aw)) / m
    expected = base + np.sum(w * aw) * share
    variance = np.sum(w * w * (1.0 - aw)) / m + np.sum(w * w * aw) * share
    stat = float(np.sum((observed - expected) ** 2 / variance))
    dof = m - 2
    return {"chi2": stat, "dof": dof, "p_value": float(chi2.sf(stat, dof)), "n_bins": m}


def toa_epoch(model: TimingModel, t_mid: MissionTime, theta_cycles: float):
    """(SSB TDB where phase = k + theta, k) with k the integer cycle nearest t_mid: the TOA's
    pulse number (two Newton steps)."""
    k0, f0 = model.phase(t_mid)
    t = t_mid
    target_k, target_f = int(k0), float(theta_cycles)
    for _ in range(3):
        k, f = model.phase(t)
        err = (int(k) - target_k) + (float(f) - target_f)
        t = t - err / float(model.frequency_hz(t))
    return t, target_k


def span_indices(t: MissionTime, span_s: float | None = None,
                 photons_per_span: int | None = None):
    """Lists of photon indices, in time order: per span of span_s seconds from the first photon,
    or per `photons_per_span` consecutive photons (a last remainder of fewer than half that
    joins the span before it, so no TOA rests on a handful of photons); neither: one span."""
    order = np.lexsort((t.frac, t.sec))
    if photons_per_span is not None:
        n = order.size
        cuts = list(range(photons_per_span, n, photons_per_span))
        if cuts and n - cuts[-1] < photons_per_span / 2:
            cuts.pop()
        return np.split(order, cuts)
    if span_s is None:
        return [order]
    x = t[order] - t[order[0]]
    k = np.floor(x / span_s).astype(np.int64)         # non-decreasing: `order` sorts the times
    return np.split(order, np.flatnonzero(np.diff(k)) + 1)


def photons_for_sigma(n_photons: int, sigma_all_us: float, target_sigma_us: float) -> int:
    """Photons per TOA for a target sigma: sigma scales as 1/sqrt(photons) at the whole file's
    pulsed fraction and profile, so N = n (sigma_all / target)^2 (rounded up)."""
    return int(math.ceil(n_photons * (sigma_all_us / target_sigma_us) ** 2))


def estimate_toas(phot: PhotonPhases, template_obj, span_s=None, max_false_alarm=1e-3,
                  max_sigma_cycles=0.05, photons_per_span=None) -> list[dict]:
    """One record per span: TOA (SSB TDB), sigma, H-test, mismatch chi-square, status."""
    tpl = template_obj.pulse_template()
    weights = phot.events.weights
    est = ToaEstimator(tpl, max_events=max(len(phot.phase_frac), 1),
                       max_false_alarm=max_false_alarm, max_sigma_cycles=max_sigma_cycles)
    out = []
    for idx in span_indices(phot.ssb_tdb, span_s, photons_per_span):
        ph = phot.phase_frac[idx]
        w = None if weights is None else weights[idx]
        if w is None:
            res = est.estimate_phases(ph)
        else:
            res = estimate_weighted(tpl, ph, w, max_false_alarm, max_sigma_cycles)
        t = phot.ssb_tdb[idx]
        t_mid = t[0] + 0.5 * float(t[-1] - t[0])
        rec = {"n_events": int(idx.size), "status": names(ToaStatus).get(res.status, "?"),
               "reason": res.reason, "h_test": res.h_test, "false_alarm": res.false_alarm,
               "theta_cycles": res.theta_cycles, "sigma_cycles": res.sigma_theta_cycles,
               "pulsed_fraction": res.pulsed_fraction, "weighted": w is not None,
               "span_start_mjd": _mjd(t[0]), "span_end_mjd": _mjd(t[-1])}
        if math.isfinite(res.theta_cycles):
            f_hz = float(phot.model.frequency_hz(t_mid))
            toa, pulse_number = toa_epoch(phot.model, t_mid, res.theta_cycles)
            mism = template_mismatch(tpl, ph, w, res.theta_cycles, res.pulsed_fraction)
            rec.update({"toa": toa, "toa_mjd_tdb": _mjd(toa), "pulse_number": pulse_number,
                        "frequency_hz": f_hz,
                        "residual_s": res.theta_cycles / f_hz,
                        "sigma_s": res.sigma_theta_cycles / f_hz,
                        "sigma_us": 1e6 * res.sigma_theta_cycles / f_hz, "mismatch": mism})
        out.append(rec)
    return out


def _mjd(t: MissionTime) -> str:

    return str(mission_to_mjd_decimal(t).quantize(Decimal("1e-15")))
