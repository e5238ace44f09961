"""A ground segment that earns each timing-model upload.

Per pulsar, simulated ground TOAs (a stated cadence, white TOA noise and span, `GROUND_TIMING`)
are generated from the truth's phase (anything with `phase(t)` and `frequency_hz(t)`, e.g.
`sim.truth.pint_phase.NoisyTruth`: PINT phase + the truth's red noise and glitches). They are fitted by
linearised weighted least squares against the catalogue model (`ephemeris.timing_model`) for a
phase offset, dF0 and dF1 at the fit epoch (the last TOA); binary and astrometric parameters are
held at their catalogue values. The TOAs are barycentric: the ground's own barycentring error is
not simulated. They are what the ground's TOA template measures: a template whose zero point
is `template_offset_cycles` (`sim.ground.template_offset`) away from the generating profile's makes
every pulse look late by that phase, and the fit absorbs it into the model's phase offset.

The upload carries the fitted model, the parameter covariance (cycles, Hz, Hz/s) and the
delivery epoch (fit epoch + latency). `phase_variance_cycles2(t)` is the model's predicted phase
error variance g(t)^T C g(t), g = (1, dt, dt^2/2): what the filter's timing-model error uses.

Red-noise rule (`red_noise=True`, what the closed loop uses): when the fit's chi-square exceeds
its dof (reduced chi-square > 1, RED_NOISE_RULE = "excess"), the white-noise covariance is taken
as too small. The ground then estimates the density q (s^2/s^3) of random-walk frequency
modulation (the red-noise form assumed; its level comes from these TOAs only, not from the
truth's noise function) by the method of moments: E[chi2] = dof + q * tr(R K1 R^T) / sigma^2,
R the fit's residual projector and K1 the process's TOA covariance at q = 1. It adds q times the
fitted parameters' exact error covariance under that process (C_red = B K1 B^T F0^2, the
process seen back from the fit epoch, `_rwfm_covariance_s2`) to C, and uploads q: after the
fit epoch the flight adds q a^3 / 3 (s^2) for the noise still to come
(`flightnav.upload_covariance`). At or below the dof: q = 0 and C is the white-noise one.
Why not the 99% point ("p99"): with one year of 14-day TOAs it misses red noise that matters
for the prediction; measured on B1821-24 (60 seeds, 27 TOAs of 1 us), the mean squared
normalised phase error at 90 days was 3.7 with "p99" and 2.2 with "excess" (1.15 with the true
q, `known_q`, 100 seeds): the moment estimate from 24 dof is noisy, so a few uploads still under-state their error.
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

import numpy as np
from scipy.special import gammaincinv

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime


@dataclass(frozen=True)
class GroundTiming:
    """Stated ground timing programme of one pulsar."""

    cadence_days: float
    toa_sigma_s: float
    span_days: float
    latency_days: float


# Stated values (U): radio timing-array-like MSP programmes (PPTA/NANOGrav: 2-4 weeks cadence,
# 0.1-1 us TOAs, a year of data); young pulsars monitored daily over a month at ~20 us.
MSP_TIMING = GroundTiming(cadence_days=14.0, toa_sigma_s=1.0e-6, span_days=365.0,
                          latency_days=2.0)
YOUNG_TIMING = GroundTiming(cadence_days=1.0, toa_sigma_s=20e-6, span_days=30.0,
                            latency_days=1.0)
# "excess": any chi-square above its dof; "p99": above its 99% point (too late: see docstring)
RED_NOISE_RULE = "excess"
GROUND_TIMING = {
    "B1937+21": GroundTiming(14.0, 0.2e-6, 365.0, 2.0),
    "J0437-4715": GroundTiming(14.0, 0.1e-6, 365.0, 2.0),
    "B1821-24": GroundTiming(14.0, 1.0e-6, 365.0, 2.0),
}


def ground_timing(pulsar) -> GroundTiming:
    return GROUND_TIMING.get(pulsar.name, MSP_TIMING if pulsar.kind == "ms" else YOUNG_TIMING)


@dataclass
class GroundUpload:
    """One earned upload."""

    pulsar_name: str
    model: object                 # ephemeris.timing_model.TimingModel, PEPOCH = fit_epoch
    fit_epoch: MissionTime
    delivered_at: MissionTime
    covariance: np.ndarray        # (3, 3): phase offset (cycles), dF0 (Hz), dF1 (Hz/s)
    params: np.ndarray            # fitted (phase offset, dF0, dF1) vs the catalogue model
    n_toas: int
    reduced_chi2: float
    f0_hz: float
    red_noise_q: float = 0.0      # s^2/s^3: random-walk FM density estimated from the fit

    def phase_variance_cycles2(self, t: MissionTime):
        """Predicted variance of the uploaded model's phase error at epoch(s) t (cycles^2)."""
        age = np.asarray(t - self.fit_epoch, dtype=np.float64)
        g = _design(age)
        white = np.einsum("...i,ij,...j->...", g, self.covariance, g)
        return white + self.red_noise_q * np.maximum(age, 0.0) ** 3 / 3.0 * self.f0_hz ** 2

    def phase_sigma_s(self, t: MissionTime):
        return np.sqrt(self.phase_variance_cycles2(t)) / self.f0_hz


def _design(dt_s):
    dt = np.asarray(dt_s, dtype=np.float64)
    return np.stack([np.ones_like(dt), dt, 0.5 * dt * dt], axis=-1)


def simulate_toas(truth, fit_epoch: MissionTime, timing: GroundTiming, rng):
    """Barycentric ground TOAs: the pulse nearest each cadence epoch, plus white noise (s)."""
    n = int(np.floor(timing.span_days / timing.cadence_days)) + 1
    offsets = -np.arange(n)[::-1] * timing.cadence_days * DAY_S
    t = fit_epoch + offsets
    for _ in range(2):                      # Newton on the truth phase to the nearest pulse
        _, frac = truth.phase(t)
        t = t + (-np.asarray(frac) / np.asarray(truth.frequency_hz(t)))
    return t + timing.toa_sigma_s * rng.standard_normal(n)


def _rwfm_covariance_s2(dt_s):
    """TOA covariance (s^2) of random-walk FM at q = 1, as seen back from the fit epoch.

    Reversed in time from the fit epoch, delta_t(t_f - s) = delta_t(t_f) - y(t_f) s + w(s), w a
    random-walk FM started at s = 0 with zero value and rate, independent of the noise after
    t_f. The first two terms are what the fit estimates, so the fitted parameters' error is the
    fit of w alone: cov(w(s1), w(s2)) = lo^2 hi / 2 - lo^3 / 6 (lo, hi = min, max of s1, s2).
    """
    s = -np.asarray(dt_s, dtype=np.float64)
    lo, hi = np.minimum.outer(s, s), np.maximum.outer(s, s)
    return lo * lo * hi / 2.0 - lo ** 3 / 6.0


def red_noise_threshold(dof: int) -> float:
    """Chi-square above which the fit is said to show red noise (RED_NOISE_RULE)."""
    if RED_NOISE_RULE == "excess":
        return float(dof)
    # scipy.stats.chi2.ppf(0.99, dof)'s own formula (the same double) without importing
    # scipy.stats (~0.8 s of the run)
    return float(2 * gammaincinv(dof / 2, 0.99))


def _red_noise(dt, a, scale, toa_sigma_s, f0, chi2, dof, known_q=None):
    """(q, C_red at q = 1: cycles^2, Hz^2, ...) of the stated rule (or of a known q)."""
    if known_q is None and chi2 <= red_noise_threshold(dof):
        return 0.0, np.zeros((a.shape[1], a.shape[1]))
    k = _rwfm_covariance_s2(dt)
    b = np.linalg.pinv(a * scale) * scale[:, None]        # (p, N): the WLS fit (equal weights)
    resid_proj = np.eye(len(dt)) - a @ b
    expected_per_q = float(np.trace(resid_proj @ k @ resid_proj.T)) / toa_sigma_s ** 2
    q = max(0.0, (chi2 - dof) / expected_per_q) if known_q is None else float(known_q)
    c_red = (b @ k @ b.T) * f0 ** 2          # the fit of w: (phase, dF0, dF1) errors, cycles
    return q, 0.5 * (c_red + c_red.T)


def fit_upload(pulsar, toas: MissionTime, toa_sigma_s: float, latency_days: float,
               scale_by_chi2: bool = False, red_noise: bool = False,
               known_q: float | None = None, glitch_epochs_s=()) -> GroundUpload:
    """WLS fit of (phase offset, dF0, dF1) at the last TOA against the catalogue model.

    `glitch_epochs_s`: glitches the ground knows of (TDB s since J2000). One inside the TOAs'
    span adds a column (t - t_g for TOAs before it, else 0): the frequency step, fitted with the
    rest and marginalised out of the uploaded covariance, as a timing package fits GLF0. The
    model uploaded is the post-glitch one (the fit epoch is the last TOA).
    `known_q`: a red-noise density known beforehand (tests of the C_red algebra)."""
    ref = pulsar.timing_model
    fit_epoch = toas[len(toas) - 1]
    f0 = float(pulsar.f0_hz)
    _, frac = ref.phase(toas)
    resid = -np.asarray(frac, dtype=np.float64)            # the model must add this phase
    dt = np.asarray(toas - fit_epoch, dtype=np.float64)
    span = max(float(np.max(np.abs(dt))), 1.0)
    a, scale = _design_with_glitches(dt, float(fit_epoch.to_seconds()), glitch_epochs_s, span)
    w = 1.0 / (toa_sigma_s * f0) ** 2
    cov_scaled = np.linalg.inv((a * scale).T @ (a * scale) * w)
    params = scale * (cov_scaled @ ((a * scale).T @ resid) * w)
    cov = cov_scaled * np.outer(scale, scale)
    chi2 = float(np.sum((resid - a @ params) ** 2) * w)
    dof = max(1, len(resid) - a.shape[1])
    if scale_by_chi2:
        cov = cov * max(1.0, chi2 / dof)
    q = 0.0
    if red_noise:
        q, c_red = _red_noise(dt, a, scale, toa_sigma_s, f0, chi2, dof, known_q)
        cov = cov + q * c_red
    cov = cov[:3, :3]                         # glitch steps marginalised out
    cov = 0.5 * (cov + cov.T)                 # exactly symmetric: the bits the flight checks
    base = ref.rebased(fit_epoch)
    model = base.with_params(F0=base.par.get_decimal("F0") + Decimal(repr(float(params[1]))),
                             F1=base.par.get_decimal("F1", 0) + Decimal(repr(float(params[2]))))
    model = model.with_phase_offset(float(params[0]))
    return GroundUpload(pulsar.name, model, fit_epoch, fit_epoch + latency_days * DAY_S, cov,
                        params[:3], len(resid), chi2 / dof, f0, q)


def _design_with_glitches(dt, fit_s: float, glitch_epochs_s, span: float):
    """Design matrix (N, 3 + glitches in the span) and its column scales."""
    cols = [_design(dt)]
    scales = [1.0, 1.0 / span, 1.0 / span ** 2]
    for tg in sorted(float(g) for g in glitch_epochs_s):
        rel = tg - fit_s                                  # the glitch epoch relative to the fit
        if dt[0] < rel < dt[-1] and np.count_nonzero(dt < rel) >= 2:
            cols.append(np.minimum(dt - rel, 0.0)[:, None])
            scales.append(1.0 / span)
    return np.hstack(cols), np.array(scales)


def earn_upload(pulsar, truth, fit_epoch: MissionTime, rng, timing: GroundTiming | None = None,
                scale_by_chi2: bool = False, red_noise: bool = False,
                known_q: float | None = None,
                template_offset_cycles: float = 0.0) -> GroundUpload:
    """Simulate the ground TOAs up to `fit_epoch` and fit them: the upload and its covariance.
    `template_offset_cycles`: the zero point of the ground's TOA template against the true
    profile (its TOAs are late by that phase)."""
    timing = timing or ground_timing(pulsar)
    start_s = getattr(truth, "t_start_s", None)
    first_s = float(fit_epoch.to_seconds()) - timing.span_days * DAY_S
    if start_s is not None and first_s < start_s - 1.0:
        raise ValueError(f"ground segment: {pulsar.name}: ground TOAs from {first_s:.0f} s but the "
                         f"truth's realisation starts at {start_s:.0f} s (TDB s since J2000)")
    toas = simulate_toas(truth, fit_epoch, timing, rng)
    if template_offset_cycles:
        toas = toas + float(template_offset_cycles) / np.asarray(truth.frequency_hz(toas))
    # the ground sees a glitch in its residuals; its epoch is taken as known (stated)
    glitches = [tg for tg, _ in getattr(truth, "glitches", ())]
    return fit_upload(pulsar, toas, timing.toa_sigma_s, timing.latency_days, scale_by_chi2,
                      red_noise, known_q, glitch_epochs_s=glitches)
