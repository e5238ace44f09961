"""What the linear covariance analysis needs of a scenario, built without the simulated world.

`build_inputs(scn)` gathers, from the scenario alone (no truth trajectory, no photons, no
PINT): the flight's own configuration (`sim.scenario.specs.navigator_config`), the catalogue
pulsars and the onboard ephemeris, the reference trajectory's initial state (the cruise design's
state at t0, or the scenario's position and velocity), the a priori covariance the flight load
gives the filter (`sim.ground.flight_load.initial_sigmas`), each pulsar's expected source and
background count rates (the instrument model and X-ray inputs the photon generator uses,
`sim.truth.instrument.generate_dwell`), the upload plan (delivery, fit and validity epochs; with
ground fits the covariance the fit's design gives, `expected_fit_covariance`), and the ways the
realistic world differs from the filter's model (`TrueWorld`): those become the consider
parameters and the true process noise of `sim.analysis.lincov`.
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass, field

import numpy as np

from ephemeris.constants import AU_M, DAY_S
from ephemeris.errors import InputError
from ephemeris.frames import ecliptic_to_icrf
from ephemeris.onboard import OnboardEphemeris
from ephemeris.pulsars import load_catalogue, timing_model_error_s
from ephemeris.timescales import MissionTime, utc_to_mission
from flightnav.cycle_grid import cycle_at_s
from flightnav.pulse_template import PulseTemplate
from sim.analysis.lincov_ephemeris import offset_sigmas_km
from sim.ground.flight_load import initial_sigmas
from sim.scenario.specs import ground_spec, navigator_config
from sim.truth.cruise_design import cached_or_new_design
from sim.truth.instrument import make_instrument
from sim.truth.mismatch import PARALLAX_SIGMA_MAS
from sim.truth.pulsars import MSP_REF_AGE_S, YOUNG_REF_AGE_S
from sim.truth.world import DEFAULT_START_UTC
from sim.truth.xray_sources import pulsar_inputs

KPC_M = 3.0856775814913673e19


class LincovInputError(InputError):
    """A scenario the covariance analysis cannot represent (the message says which key)."""


@dataclass
class Upload:
    """One timing-model upload as the flight will hold it (seconds since J2000, TDB)."""

    deliver_s: float
    fit_s: float
    valid_from_s: float
    valid_until_s: float
    covariance: np.ndarray | None        # (3, 3) cycles, Hz, Hz/s; None: catalogue function
    red_noise_q: float = 0.0             # s^2/s^3 stated with it


TOA_MODELS = ("estimator", "fisher")


@dataclass
class TrueWorld:
    """How the world of the scenario differs from the filter's model (expected values)."""

    clock_noise_factor: float = 1.0      # E[truth clock coefficient / filter's]
    accel_psd_m2_s3: float = 0.0         # truth's unmodelled acceleration as a white PSD
    inv_distance_sigma_1_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    srp_scale_error_rms: float | None = None   # None: the filter's prior (truth drawn from it)
    model_error_consider: bool = False   # upload errors are constant over an upload's life
    ephemeris_error_km: dict = field(default_factory=dict)   # body -> 1-sigma offset amplitude
    accel_bias_mps2: tuple = (0.0, 0.0, 0.0)   # the world's constant acceleration (ICRF)


@dataclass
class LincovInputs:
    scenario: object
    config: object                       # flightnav.config.NavigatorConfig, t0 set
    pulsars: list
    ephemeris: object
    t0_s: float
    x_ref0: np.ndarray                   # (9,) [r, v, c b, c d, srp_scale]
    P0: np.ndarray                       # (9, 9) the flight load's a priori covariance
    templates: list                      # PulseTemplate per pulsar (the generating profiles)
    rate_src_hz: np.ndarray              # expected pulsed counts per second, per pulsar
    rate_bkg_hz: np.ndarray              # expected unpulsed + background counts per second
    uploads: list                        # per pulsar: [Upload, ...] in delivery order
    catalogue_model_error: list          # per pulsar: age_s -> sigma_s (no covariance uploaded)
    true: TrueWorld
    n_cycles: int
    guidance: bool
    # each faint dwell's TOA noise: "fisher" (Gaussian at the Fisher bound, the default) or
    # "estimator" (the flight estimator's simulated errors and stated sigmas,
    # `sim.analysis.lincov_toa_errors`: ~30 s of CPU once per new count, and no closer to the
    # Monte Carlo, README "Sizing a mission")
    toa_model: str = "fisher"


def red_noise_q(pulsar, noise_on: bool) -> float:
    """The truth's random-walk FM density of `pulsar` (s^2/s^3; `sim.truth.pulsars.PulsarTruth`),
    which the ground's fit estimates from its excess chi-square: its expected value."""
    if not noise_on:
        return 0.0
    ref_age = MSP_REF_AGE_S if pulsar.kind == "ms" else YOUNG_REF_AGE_S
    sigma_ref = float(timing_model_error_s(pulsar, ref_age))
    return 3.0 * sigma_ref ** 2 / ref_age ** 3


def expected_fit_covariance(f0_hz: float, timing, q: float = 0.0) -> np.ndarray:
    """Covariance (cycles, Hz, Hz/s) of the ground's weighted least-squares fit of phase, F0, F1
    to TOAs at its cadence over its span, each of sigma `timing.toa_sigma_s`, fit epoch at the
    last TOA, plus the fit's error under random-walk FM of density q (the design and the red-noise
    term of `sim.ground.timing_fit.fit_upload`, at the expected q instead of the estimated one)."""
    n = int(math.floor(timing.span_days / timing.cadence_days)) + 1
    dt = -np.arange(n)[::-1] * timing.cadence_days * DAY_S
    span = max(float(np.max(np.abs(dt))), 1.0)
    scale = np.array([1.0, 1.0 / span, 1.0 / span ** 2])
    a = np.stack([np.ones_like(dt), dt, 0.5 * dt * dt], axis=-1)
    w = 1.0 / (timing.toa_sigma_s * f0_hz) ** 2
    cov = np.linalg.inv((a * scale).T @ (a * scale) * w) * np.outer(scale, scale)
    if q > 0:
        s = -dt
        lo, hi = np.minimum.outer(s, s), np.maximum.outer(s, s)
        k1 = lo * lo * hi / 2.0 - lo ** 3 / 6.0     # RWFM TOA covariance seen from the fit epoch
        b = np.linalg.pinv(a * scale) * scale[:, None]
        cov = cov + q * (b @ k1 @ b.T) * f0_hz ** 2
    return 0.5 * (cov + cov.T)


def _initial_reference(scn):
    """(t0 MissionTime, r0, v0) of the reference trajectory."""
    tj = scn.trajectory
    if tj.kind == "cruise_to_mars":
        design = cached_or_new_design()
        if tj.cruise_offset_days != 0.0:
            raise LincovInputError(f"{scn.source}: trajectory.cruise_offset_days: the covariance "
                                   "analysis starts at the design's start (0 only)")
        return (MissionTime.from_seconds(design["t_start_s"]), np.array(design["r0_m"]),
                np.array(design["v0_mps"]))
    if tj.kind == "oem":
        raise LincovInputError(f"{scn.source}: trajectory.kind = \"oem\": the covariance analysis "
                               "needs a dynamical reference (cruise_to_mars or a state)")
    t0 = utc_to_mission(getattr(scn.scenario, "start_utc", None) or DEFAULT_START_UTC)
    return (t0, ecliptic_to_icrf(np.array(tj.position_au) * AU_M),
            ecliptic_to_icrf(np.array(tj.velocity_kms) * 1e3))


def _rates(scn, pulsars):
    ins = scn.instrument
    inst = make_instrument(ins.kind)
    inst.effective_area_cm2 = ins.area_cm2
    bkg = inst.background_ph_cm2_s() * ins.background_scale
    src, unp = [], []
    for p in pulsars:
        x = pulsar_inputs(p, ins.xray_inputs)
        src.append(x["flux_ph_cm2_s"] * x["pulsed_fraction"] * ins.area_cm2)
        unp.append((bkg + x["flux_ph_cm2_s"] * (1.0 - x["pulsed_fraction"])) * ins.area_cm2)
    return np.array(src), np.array(unp)


def _uploads(scn, ground, pulsars, t0_s):
    up = ground.uploads
    out = []
    for p in pulsars:
        rows = []
        if up.enabled:
            ms = p.kind == "ms"
            interval = up.interval_days_ms if ms else up.interval_days_fd
            validity = (up.validity_days_ms if ms else up.validity_days_fd) * DAY_S
            day = up.first_upload_day
            while day < scn.days:
                t = t0_s + day * DAY_S
                if up.source == "ground_fit":
                    timing = up.ground_timing[p.name]
                    fit = t - timing.latency_days * DAY_S
                    q = red_noise_q(p, scn.truth.pulsar_noise)
                    rows.append(Upload(t, fit, fit, t + validity,
                                       expected_fit_covariance(float(p.f0_hz), timing, q), q))
                else:
                    fit = t - up.fit_latency_days * DAY_S
                    rows.append(Upload(t, fit, t, t + validity, None))
                day += interval
        out.append(rows)
    return out


def _true_world(scn, pulsars, estimate_srp: bool, ephemeris_errors: bool) -> TrueWorld:
    tr, f = scn.truth, scn.filter
    realistic = not tr.idealised
    fmax = tr.clock_noise_factor_max
    # log-uniform factor in [1/fmax, fmax] (sim.truth.mismatch): its mean
    factor = ((fmax - 1.0 / fmax) / (2.0 * math.log(fmax))) if realistic and fmax > 1 else 1.0
    inv_d = np.zeros(len(pulsars))
    if realistic and tr.distance_error:
        for i, p in enumerate(pulsars):
            px = float(p.par.get_decimal("PX", 0)) if "PX" in p.par else 0.0
            sig = PARALLAX_SIGMA_MAS.get(p.name)
            if sig and px / sig >= 5.0:
                inv_d[i] = sig / KPC_M                 # 1/D = PX[mas] / kpc
            else:
                inv_d[i] = tr.dm_distance_frac_sigma / float(p.distance_m)
    # a first-order Gauss-Markov acceleration of sigma s and time constant tau has the low-
    # frequency PSD 2 s^2 tau (per axis), which is what a cruise of months sees
    psd = 2.0 * tr.unmodelled_accel_sigma_mps2 ** 2 * tr.unmodelled_accel_tau_s
    srp_rms = None
    if not tr.cr_from_prior:
        am_on = f.area_to_mass_m2_kg * f.cr_apriori
        srp_rms = abs(tr.cr * tr.area_to_mass_m2_kg / am_on - 1.0) if am_on > 0 else 0.0
    if tr.manoeuvres:
        raise LincovInputError(f"{scn.source}: truth.manoeuvres: unannounced burns are a fault "
                               "the flight answers with gating and covariance inflation, not a "
                               "linear response: run the closed loop (xnav run / ensemble)")
    if not estimate_srp:
        raise LincovInputError(f"{scn.source}: filter.estimate_srp_scale = false: the covariance "
                               "analysis supports an estimated SRP scale only")
    return TrueWorld(clock_noise_factor=factor, accel_psd_m2_s3=psd, inv_distance_sigma_1_m=inv_d,
                     srp_scale_error_rms=srp_rms,
                     model_error_consider=scn.uploads.source == "ground_fit",
                     ephemeris_error_km=offset_sigmas_km(scn) if ephemeris_errors else {},
                     accel_bias_mps2=tuple(float(a) for a in tr.unmodelled_accel_bias_mps2))


def build_inputs(scn, ephemeris_errors: bool = False,
                 toa_model: str = "fisher") -> LincovInputs:
    """The analysis inputs of scenario `scn` (see the module docstring). `ephemeris_errors`: the
    world's ephemeris offsets as consider parameters (`sim.analysis.lincov_ephemeris`; about a
    half again the time for 1.2 % of the final position variance on the default cruise).
    `toa_model`: see `LincovInputs.toa_model`."""
    if toa_model not in TOA_MODELS:
        raise LincovInputError(f"toa_model {toa_model!r}: one of {', '.join(TOA_MODELS)}")
    t0, r0, v0 = _initial_reference(scn)
    # the analysis keeps the two-state `[clock]` clock: an uploaded oscillator class's aging
    # state (`flightnav.clock_model`) is not in its state
    config = navigator_config(scn, t0)
    config = dataclasses.replace(config, noise=dataclasses.replace(config.noise, oscillator=""))
    ground = ground_spec(scn)
    cat = load_catalogue()
    missing = [n for n in scn.schedule.pulsars if n not in cat]
    if missing:
        raise LincovInputError(f"{scn.source}: schedule.pulsars: {missing[0]!r} is not in the "
                               "catalogue")
    pulsars = [cat[n] for n in scn.schedule.pulsars]
    t0_s = float(t0.sec) + float(t0.frac)
    x0 = np.zeros(9)
    x0[0:3], x0[3:6], x0[8] = r0, v0, 1.0
    sig = initial_sigmas(ground.initial)
    src, bkg = _rates(scn, pulsars)
    n_cycles = cycle_at_s(scn.days * DAY_S, scn.filter.cycle_s)   # as the closed loop
    return LincovInputs(
        scenario=scn, config=config, pulsars=pulsars, ephemeris=OnboardEphemeris.load_default(),
        t0_s=t0_s, x_ref0=x0, P0=np.diag(sig ** 2),
        # point values of the generating profile at 4096 phases: the Fisher information of the
        # flight's fallback (bin means, `from_profile`) to 1e-4, at 1/300 of its cost
        templates=[PulseTemplate.from_function(p.profile.evaluate, n=4096) for p in pulsars],
        rate_src_hz=src, rate_bkg_hz=bkg, uploads=_uploads(scn, ground, pulsars, t0_s),
        catalogue_model_error=[(lambda a, p=p: float(timing_model_error_s(p, max(a, 0.0))))
                               for p in pulsars],
        true=_true_world(scn, pulsars, bool(scn.filter.estimate_srp_scale), ephemeris_errors),
        n_cycles=n_cycles, guidance=bool(scn.guidance.enabled), toa_model=toa_model)
