"""The true timing of a pulsar: catalogue model + red timing noise + glitches, all seeded.

true phase(t) = catalogue TimingModel phase(t) + F0 * delta_t_noise(t) + glitch phases(t)

- Red timing noise: the fractional frequency offset y(t) is a random walk (random-walk FM), so
  the timing residual delta_t = integral of y grows like age^1.5 after a fit that matches phase
  and frequency: var(delta_t) = q age^3 / 3. q is set per pulsar so that the 1-sigma residual
  at the reference age equals `ephemeris.pulsars.timing_model_error_s(pulsar, ref_age)` (MSPs:
  sigma_z * 90 d, about 0.1-1 us; the Crab: about 10 us at 3 days, i.e. milliseconds over
  months). The process is drawn on a node grid and interpolated by cubic Hermite (delta_t and its
  rate y are both known at the nodes), so the phase is smooth within a dwell.
- Glitches: Poisson in time; the Crab at 0.5 per year with fractional sizes log-uniform in
  1.7e-9 .. 4.8e-7 (ephemeris/data/SOURCES.md [PM]); B1821-24 may have a microglitch (9.5e-12) at 0.05 per year;
  other MSPs none; other young pulsars 0.2 per year with the Crab's sizes (U). A glitch at t_g
  adds dF (t - t_g) to the phase (no recovery term).

`ground_model(fit_epoch)` is what a ground station uploads: the catalogue model re-based at the
fit epoch with the true phase and frequency offsets at that epoch (noise + glitches so far) plus
a realistic fit error; its prediction error then grows with age as the noise evolves.
"""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from ephemeris.constants import DAY_S, JULIAN_YEAR_S
from ephemeris.pulsars import timing_model_error_s
from ephemeris.timescales import MissionTime

MSP_REF_AGE_S = 90.0 * DAY_S
YOUNG_REF_AGE_S = 3.0 * DAY_S
CRAB_GLITCH_RATE_PER_YR = 0.5
CRAB_GLITCH_SIZE_RANGE = (1.7e-9, 4.8e-7)
B1821_MICROGLITCH = 9.5e-12
B1821_GLITCH_RATE_PER_YR = 0.05
YOUNG_GLITCH_RATE_PER_YR = 0.2
# Fit errors of a ground-station model at its epoch (1 sigma): phase (as time) and frequency.
FIT_ERROR_TIME_S = {"ms": 100e-9, "fd": 2e-6}
FIT_ERROR_FRAC_FREQ = {"ms": 1e-15, "fd": 1e-12}


class PulsarTruth:
    """The true phase of one pulsar over [t_start_s, t_end_s] (float TDB s since J2000).

    Parameters
    ----------
    pulsar : ephemeris.pulsars.Pulsar
    rng : numpy.random.Generator
    t_start_s, t_end_s : float
        Span of the realisation (the noise is zero, and frequency-matched, at t_start_s).
    noise_scale : float
        Multiplies the red-noise level (0 switches it off).
    glitches : bool or list of (epoch_s, fractional_size)
        True: draw them; False: none; a list: exactly these.
    """

    def __init__(self, pulsar, rng: np.random.Generator, t_start_s: float, t_end_s: float,
                 noise_scale: float = 1.0, glitches=True, node_step_s: float | None = None):
        self.pulsar = pulsar
        self.model = pulsar.timing_model
        self.f0_hz = float(pulsar.f0_hz)
        self.t_start_s = float(t_start_s)
        self.t_end_s = float(t_end_s)
        kind = pulsar.kind
        ref_age = MSP_REF_AGE_S if kind == "ms" else YOUNG_REF_AGE_S
        sigma_ref = float(timing_model_error_s(pulsar, ref_age))
        self.q = 3.0 * sigma_ref ** 2 / ref_age ** 3 * noise_scale ** 2   # y random-walk density
        if node_step_s is None:
            node_step_s = DAY_S if kind == "ms" else 0.125 * DAY_S
        n = max(2, int(math.ceil((self.t_end_s - self.t_start_s) / node_step_s)) + 1)
        self._nodes = self.t_start_s + np.arange(n) * node_step_s
        h = node_step_s
        # exact discretisation of (delta_t, y) driven by white noise in dy/dt of density q
        cov = self.q * np.array([[h ** 3 / 3, h ** 2 / 2], [h ** 2 / 2, h]])
        w = np.zeros((n - 1, 2))
        if self.q > 0:
            w = rng.standard_normal((n - 1, 2)) @ np.linalg.cholesky(cov).T
        dt = np.zeros(n)
        y = np.zeros(n)
        y[1:] = np.cumsum(w[:, 1])                       # y[k] = y[k-1] + w1[k-1]
        dt[1:] = np.cumsum(y[:-1] * h + w[:, 0])         # dt[k] = dt[k-1] + y[k-1] h + w0[k-1]
        self._dt = dt
        self._y = y
        if glitches is True:
            glitches = self._draw_glitches(rng)
        elif glitches is False or glitches is None:
            glitches = []
        self.glitches = [(float(t), float(s)) for t, s in glitches]

    def _draw_glitches(self, rng):
        name, kind = self.pulsar.name, self.pulsar.kind
        span_yr = (self.t_end_s - self.t_start_s) / JULIAN_YEAR_S
        if name == "B0531+21":
            rate, lo, hi = CRAB_GLITCH_RATE_PER_YR, *CRAB_GLITCH_SIZE_RANGE
        elif name == "B1821-24":
            rate, lo, hi = B1821_GLITCH_RATE_PER_YR, B1821_MICROGLITCH, B1821_MICROGLITCH
        elif kind == "fd":
            rate, lo, hi = YOUNG_GLITCH_RATE_PER_YR, *CRAB_GLITCH_SIZE_RANGE
        else:
            return []
        n = rng.poisson(rate * span_yr)
        epochs = np.sort(self.t_start_s + rng.random(n) * (self.t_end_s - self.t_start_s))
        sizes = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
        return list(zip(epochs.tolist(), sizes.tolist()))

    # -- the noise process --------------------------------------------------------------------
    def timing_noise_s(self, t_s):
        """delta_t (s): pulses arrive late by this much relative to the catalogue model."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), self._nodes[0], self._nodes[-1])
        i = np.clip(np.searchsorted(self._nodes, t, side="right") - 1, 0, len(self._nodes) - 2)
        h = self._nodes[i + 1] - self._nodes[i]
        s = (t - self._nodes[i]) / h
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * self._dt[i] + (s3 - 2 * s2 + s) * h * self._y[i]
                + (-2 * s3 + 3 * s2) * self._dt[i + 1] + (s3 - s2) * h * self._y[i + 1])

    def frac_freq_offset(self, t_s):
        t = np.clip(np.asarray(t_s, dtype=np.float64), self._nodes[0], self._nodes[-1])
        return np.interp(t, self._nodes, self._y)

    def extra_phase_cycles(self, t_s):
        """Phase added to the catalogue model at SSB epoch(s) t_s (cycles)."""
        t = np.asarray(t_s, dtype=np.float64)
        ph = -self.f0_hz * self.timing_noise_s(t)
        for tg, size in self.glitches:
            ph = ph + np.where(t > tg, size * self.f0_hz * (t - tg), 0.0)
        return ph

    def extra_frequency_hz(self, t_s):
        t = np.asarray(t_s, dtype=np.float64)
        df = -self.f0_hz * self.frac_freq_offset(t)
        for tg, size in self.glitches:
            df = df + np.where(t > tg, size * self.f0_hz, 0.0)
        return df

    # -- the TimingModel-like interface -------------------------------------------------------
    def phase(self, t: MissionTime):
        """True phase at SSB TDB time(s) t: (int64 cycles, float64 fraction in [-0.5, 0.5))."""
        cyc, frac = self.model.phase(t)
        extra = self.extra_phase_cycles(t.to_seconds())
        tot = np.asarray(frac, dtype=np.float64) + extra
        whole = np.floor(tot + 0.5)
        return np.asarray(cyc, dtype=np.int64) + whole.astype(np.int64), tot - whole

    def frequency_hz(self, t: MissionTime):
        return np.asarray(self.model.frequency_hz(t)) + self.extra_frequency_hz(t.to_seconds())

    # -- ground uploads -----------------------------------------------------------------------
    def ground_model(self, fit_epoch: MissionTime, rng: np.random.Generator | None = None):
        """The TimingModel a ground station uploads, fitted at `fit_epoch`.

        Matches the true phase and frequency at the epoch up to a fit error (FIT_ERROR_*, drawn
        from `rng`; none when rng is None); its error then grows with age as the noise evolves.
        """
        kind = self.pulsar.kind
        t_s = float(fit_epoch.to_seconds())
        dphi = float(self.extra_phase_cycles(np.array(t_s)))
        df = float(self.extra_frequency_hz(np.array(t_s)))
        if rng is not None:
            dphi += self.f0_hz * FIT_ERROR_TIME_S[kind] * float(rng.standard_normal())
            df += self.f0_hz * FIT_ERROR_FRAC_FREQ[kind] * float(rng.standard_normal())
        base = self.model.rebased(fit_epoch)
        f0 = base.par.get_decimal("F0") + Decimal(repr(df))
        return base.with_params(F0=f0).with_phase_offset(dphi)
