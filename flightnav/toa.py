"""TOA estimation for one dwell: photon phases, maximum-likelihood phase offset, Fisher sigma,
detection test, and the delta-correction measurement for the EKF.

Flight code: no exceptions escape `ToaEstimator.estimate_*`; every refusal is a status code
with a reason string (`ToaResult.status`, `ToaResult.reason`). Buffers are allocated once at
construction for `max_events` events. The chain lives in three files: the template
(`flightnav.pulse_template`), the dwell context and phase series (`flightnav.phase_prediction`),
and the likelihood estimator here; all three names are importable from this module.

Chain for a dwell (docs/interfaces.md, "TOA measurement"):

1. clock readings -> craft-TDB offsets x from the dwell reference epoch (`flightnav.barycentre`);
2. x -> pulse phase with a `PhasePredictor`: the timing model is evaluated exactly (MissionTime,
   integer cycles + fraction) at Chebyshev nodes of short segments of the dwell, after the exact
   SSB delay of the estimated trajectory, and a per-segment polynomial in x ("polyco", fitted
   as a Chebyshev series, evaluated by Horner) carries the phase to each event (residual
   reported, checked << 1 ns in the tests);
3. unbinned Poisson likelihood (docs/physics.md section 5) with intensity
   lambda(phi) = N [(1 - a) + a f(phi - theta)], a the pulsed fraction of the counts, maximised
   over (theta, a): a coarse grid in theta by FFT correlation of the phase histogram with
   log lambda, then 2-D Newton with backtracking. Above `unbinned_max` events the likelihood is
   evaluated on a fine phase histogram (2^14 bins by default: 95 ns for a 1.56 ms pulsar), which
   is statistically equivalent when bins are much narrower than the pulse;
4. sigma_theta from the expected Fisher information of (theta, a), marginal over a;
5. detection by the H-test (de Jager & Buesching 2010, false-alarm probability exp(-0.4 H)) and
   a refusal when sigma_theta is too large for the Gaussian error model;
6. the template-mismatch test (`flightnav.toa_mismatch`): chi-square of the folded counts against
   the fitted model; a dwell whose profile is not the template's (a drifting timing model, a
   wrong template) is refused rather than given a sigma that does not describe its error;
7. prior-aided tracking (`flightnav.toa_tracking`): when the caller gives the predicted phase's
   1 sigma and it is narrow, a dwell step 5 refuses (too faint to detect over all phases) is
   fitted inside the window the prediction allows, behind a lock test with a bounded
   false-alarm rate, and returned as TRACKED with its curvature sigma (then step 6).

Sign convention of the measurement: theta is the shift of the template in predicted phase, so
dt = theta / F is the observed-minus-predicted TOA (s), referred to SSB time. With the predicted
phase built from the estimated position r_est and clock bias b_est,
z = c dt = H [r_true - r_est; b_true - b_est] + noise,
H_position = -c d(delay)/dr = -(n + (n (n.r) - r)/D + Shapiro partial c),
H_clock_bias = +c (1 + d(delay)/dx) (a clock reading ahead makes photons look late).
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.constants import C_MPS
from flightnav import barycentre as bc
from flightnav.phase_prediction import DwellContext, PhasePredictor  # noqa: F401 (public here)
from flightnav.pulse_template import PulseTemplate  # noqa: F401 (public here)
from flightnav.status import ToaStatus, names
from flightnav.toa_mismatch import (MISMATCH_BINS, MISMATCH_FALSE_ALARM,  # noqa: F401
                                    MismatchTest)
from flightnav.toa_tracking import (TRACK_FALSE_ALARM, TRACK_MAX_PRIOR_SIGMA_CYCLES,
                                    TRACK_WINDOW_N_SIGMA, PriorTracker)

H_TEST_HARMONICS = 20


def h_test_false_alarm(h: float) -> float:
    """False-alarm probability of an H-test value (de Jager & Buesching 2010: exp(-0.4 H))."""
    return float(math.exp(-0.4 * max(h, 0.0)))


# -- result ----------------------------------------------------------------------------------------

class ToaResult:
    """Outcome of one dwell. `status` 0 means a usable measurement; otherwise `reason` says why."""

    __slots__ = ("status", "reason", "n_events", "theta_cycles", "sigma_theta_cycles",
                 "pulsed_fraction", "source_counts", "background_counts", "h_test",
                 "false_alarm", "frequency_hz", "dt_s", "sigma_s", "epoch", "z_m", "sigma_m",
                 "h_position", "h_clock_bias", "log_likelihood_ratio", "mismatch_chi2",
                 "mismatch_bins", "mismatch_threshold", "log_bayes_factor",
                 "prior_sigma_cycles")

    def __init__(self):
        self.reset()

    def reset(self):
        self.status = ToaStatus.EMPTY
        self.reason = "no estimate"
        self.n_events = 0
        self.theta_cycles = float("nan")
        self.sigma_theta_cycles = float("nan")
        self.pulsed_fraction = float("nan")
        self.source_counts = float("nan")
        self.background_counts = float("nan")
        self.h_test = float("nan")
        self.false_alarm = float("nan")
        self.frequency_hz = float("nan")
        self.dt_s = float("nan")
        self.sigma_s = float("nan")
        self.epoch = None
        self.z_m = float("nan")
        self.sigma_m = float("nan")
        self.h_position = np.full(3, np.nan)
        self.h_clock_bias = float("nan")
        self.log_likelihood_ratio = float("nan")
        self.mismatch_chi2 = float("nan")       # template-mismatch chi-square (NaN: not run)
        self.mismatch_bins = 0
        self.mismatch_threshold = float("nan")
        self.log_bayes_factor = float("nan")    # prior-aided lock test (NaN: not tracked)
        self.prior_sigma_cycles = float("nan")  # the prior phase sigma tracking used

    def refuse(self, status, reason):
        self.status = status
        self.reason = reason
        return self

    @property
    def ok(self) -> bool:
        """A usable measurement: detected (OK) or tracked inside the prior window (TRACKED)."""
        return self.status in (ToaStatus.OK, ToaStatus.TRACKED)

    def as_dict(self):
        d = {k: getattr(self, k) for k in self.__slots__ if k not in ("epoch", "h_position")}
        d["status_name"] = names(ToaStatus).get(self.status, "?")
        d["h_position"] = self.h_position.tolist()
        return d


# -- the estimator ---------------------------------------------------------------------------------

class ToaEstimator:
    """Maximum-likelihood phase offset of one dwell, with preallocated buffers.

    Parameters
    ----------
    template : PulseTemplate
    max_events : int
        Capacity (events per dwell).
    n_fine_bins : int
        Phase histogram used for the likelihood above `unbinned_max` events.
    n_coarse_bins : int
        Grid of the coarse search in theta.
    unbinned_max : int
        Up to this many events the likelihood is evaluated on the events themselves.
    max_false_alarm : float
        Largest H-test false-alarm probability accepted as a detection.
    max_sigma_cycles : float
        Largest sigma_theta accepted (beyond it the Gaussian error model is not credible).
    mismatch_bins : int
        Template-mismatch test (`flightnav.toa_mismatch`): most phase bins (a power of two
        >= 8 dividing n_fine_bins and n_coarse_bins; 0 turns the test off).
    mismatch_false_alarm : float
        Its false-alarm probability on a dwell drawn from the template.
    track_n_sigma, track_false_alarm, track_max_prior_sigma_cycles : float
        Prior-aided tracking (`flightnav.toa_tracking`) of a dwell the detection refuses, when
        the caller gives the predicted phase sigma: window half-width (prior sigmas), the lock
        test's false-alarm bound, and the widest prior tracked.
    """

    def __init__(self, template: PulseTemplate, max_events: int = 10_000_000,
                 n_fine_bins: int = 16384, n_coarse_bins: int = 1024, unbinned_max: int = 16384,
                 max_false_alarm: float = 1e-3, max_sigma_cycles: float = 0.05,
                 mismatch_bins: int = MISMATCH_BINS,
                 mismatch_false_alarm: float = MISMATCH_FALSE_ALARM,
                 track_n_sigma: float = TRACK_WINDOW_N_SIGMA,
                 track_false_alarm: float = TRACK_FALSE_ALARM,
                 track_max_prior_sigma_cycles: float = TRACK_MAX_PRIOR_SIGMA_CYCLES):
        self.template = template
        self.max_events = int(max_events)
        self.n_fine_bins = int(n_fine_bins)
        self.n_coarse_bins = int(n_coarse_bins)
        self.unbinned_max = int(unbinned_max)
        self.max_false_alarm = float(max_false_alarm)
        self.max_sigma_cycles = float(max_sigma_cycles)
        self._x = np.empty(self.max_events)
        self._phase = np.empty(self.max_events)
        self._fine_centres = (np.arange(self.n_fine_bins) + 0.5) / self.n_fine_bins
        cph = np.arange(self.n_coarse_bins) / self.n_coarse_bins
        self._coarse_f = template.evaluate(cph)
        self._alpha_max = 0.999 / (1.0 - template.f_min) if template.f_min < 1 else 0.999
        self._alpha_grid = np.array([0.02, 0.1, 0.3, 0.6, 0.9]) * min(1.0, self._alpha_max)
        # conj(FFT(log g)) of the coarse template at each grid alpha: the same for every dwell
        self._coarse_logg_conj_fft = [np.conj(np.fft.rfft(np.log((1.0 - a) + a * self._coarse_f)))
                                      for a in self._alpha_grid]
        self.mismatch = MismatchTest(template, mismatch_bins, mismatch_false_alarm,
                                     self.n_fine_bins)
        self.tracker = PriorTracker(template, self._loglike, self._alpha_max,
                                    max(self.unbinned_max, self.n_fine_bins), track_n_sigma,
                                    track_false_alarm, track_max_prior_sigma_cycles)

    # ---- phases -> estimate
    def estimate_phases(self, phases, result: ToaResult | None = None,
                        prior_sigma_cycles: float | None = None) -> ToaResult:
        """Estimate from event phases (cycles; any real values, folded here). With
        `prior_sigma_cycles` (the predicted phase's 1 sigma about 0), a dwell the detection
        refuses is tracked inside the prior window when the tracker applies."""
        res = result if result is not None else ToaResult()
        res.reset()
        p = np.asarray(phases)
        n = p.shape[0] if p.ndim == 1 else 0
        res.n_events = n
        if p.ndim != 1 or n == 0:
            return res.refuse(ToaStatus.EMPTY, "no events in the dwell")
        if n > self.max_events:
            return res.refuse(ToaStatus.TOO_MANY_EVENTS,
                              f"{n} events exceed capacity {self.max_events}")
        if not np.all(np.isfinite(p)):
            return res.refuse(ToaStatus.NONFINITE, "non-finite event phase")
        ph = self._phase[:n]
        np.subtract(p, np.floor(p), out=ph)
        return self._estimate_points(ph, None, float(n), res, prior_sigma_cycles=prior_sigma_cycles)

    def estimate_histogram(self, counts, result: ToaResult | None = None) -> ToaResult:
        """Estimate from counts in n_fine_bins equal phase bins (binned Monte Carlo path)."""
        res = result if result is not None else ToaResult()
        res.reset()
        c = np.asarray(counts, dtype=np.float64)
        if c.shape != (self.n_fine_bins,) or not np.all(np.isfinite(c)) or np.any(c < 0):
            return res.refuse(ToaStatus.NONFINITE, "histogram has the wrong shape or bad counts")
        n = float(np.sum(c))
        res.n_events = int(n)
        if n <= 0:
            return res.refuse(ToaStatus.EMPTY, "no events in the dwell")
        nz = c > 0
        return self._estimate_points(self._fine_centres[nz], c[nz], n, res, hist=c)

    def estimate_dwell(self, clock_ns, ctx: DwellContext, result: ToaResult | None = None,
                       prior_sigma_cycles: float | None = None):
        """Full chain for one dwell: clock readings -> phases -> estimate -> measurement
        (`prior_sigma_cycles`: as in `estimate_phases`)."""
        res = result if result is not None else ToaResult()
        res.reset()
        if ctx.status != ToaStatus.OK:
            return res.refuse(ctx.status, ctx.reason)
        c = np.asarray(clock_ns)
        n = c.shape[0] if c.ndim == 1 else 0
        res.n_events = n
        if n == 0:
            return res.refuse(ToaStatus.EMPTY, "no events in the dwell")
        if n > self.max_events:
            return res.refuse(ToaStatus.TOO_MANY_EVENTS,
                              f"{n} events exceed capacity {self.max_events}")
        if c.dtype.kind == "f":
            if not np.all(np.isfinite(c)):
                return res.refuse(ToaStatus.NONFINITE, "non-finite clock reading")
            c = c.astype(np.int64)
        elif c.dtype.kind not in "iu":
            return res.refuse(ToaStatus.NONFINITE, f"clock readings of dtype {c.dtype}")
        if np.any(c[1:] < c[:-1]):
            k = int(np.argmax(c[1:] < c[:-1]))
            return res.refuse(ToaStatus.OUT_OF_ORDER, f"event {k + 1} earlier than event {k}")
        if c[0] < ctx.start_clock_ns or c[-1] > ctx.end_clock_ns:
            return res.refuse(ToaStatus.OUTSIDE_DWELL,
                              f"events span clock {int(c[0])}..{int(c[-1])} ns outside the dwell "
                              f"{ctx.start_clock_ns}..{ctx.end_clock_ns} ns")
        x = self._x[:n]
        bc.clock_to_tdb_offsets(c, ctx.start_clock_ns, ctx.clock_drift, ctx.rate_poly, out=x)
        ph = self._phase[:n]
        ctx.predictor.fold(x, ph)
        if not np.all(np.isfinite(ph[:: max(1, n // 1024)])):
            return res.refuse(ToaStatus.NONFINITE, "non-finite phase from the timing model")
        self._estimate_points(ph, None, float(n), res, prior_sigma_cycles=prior_sigma_cycles)
        if not res.ok:
            return res
        f_hz = ctx.predictor.frequency_ssb_hz
        res.frequency_hz = f_hz
        res.dt_s = res.theta_cycles / f_hz
        res.sigma_s = res.sigma_theta_cycles / f_hz
        res.epoch = ctx.t_ref + float(np.mean(x))
        res.z_m = C_MPS * res.dt_s
        res.sigma_m = C_MPS * res.sigma_s
        res.h_position = -C_MPS * ctx.partials_s_per_m
        res.h_clock_bias = C_MPS * (1.0 + ctx.predictor.delay_rate)
        return res

    # ---- the likelihood
    def _estimate_points(self, ph, w, n, res, hist=None, prior_sigma_cycles=None):
        n_pts = ph.shape[0]
        if w is None and n_pts > self.unbinned_max:
            idx = (ph * self.n_fine_bins).astype(np.int64)
            np.minimum(idx, self.n_fine_bins - 1, out=idx)
            hist = np.bincount(idx, minlength=self.n_fine_bins).astype(np.float64)
            nz = hist > 0
            ph, w = self._fine_centres[nz], hist[nz]
        # detection: H-test (bin centres instead of phases: attenuation sinc(pi k / M) ~ 1 - 6e-6)
        h = self._h_test(ph, w, n, hist)
        res.h_test = h
        res.false_alarm = h_test_false_alarm(h)
        theta, alpha, logl_ratio, ok = self._maximise(ph, w, n)
        res.log_likelihood_ratio = logl_ratio
        track = self.tracker.applies(prior_sigma_cycles)
        if not ok:
            if track:
                return self._track(ph, w, n, prior_sigma_cycles, res)
            return res.refuse(ToaStatus.FIT_FAILED, "likelihood maximisation did not converge")
        res.theta_cycles = theta
        res.pulsed_fraction = alpha
        res.source_counts = alpha * n
        res.background_counts = (1.0 - alpha) * n
        if alpha > 0:
            fis = self.template.fisher_cycles2(n, alpha)
            det = fis[0, 0] * fis[1, 1] - fis[0, 1] ** 2
            var = fis[1, 1] / det if det > 0 and fis[1, 1] > 0 else float("inf")
            res.sigma_theta_cycles = math.sqrt(var) if var > 0 else float("inf")
        else:
            res.sigma_theta_cycles = float("inf")
        if track and (res.false_alarm > self.max_false_alarm or
                      not res.sigma_theta_cycles <= self.max_sigma_cycles):
            return self._track(ph, w, n, prior_sigma_cycles, res)
        if res.false_alarm > self.max_false_alarm:
            return res.refuse(ToaStatus.NOT_DETECTED,
                              f"no pulse detected: H = {h:.1f}, false-alarm probability "
                              f"{res.false_alarm:.2g} > {self.max_false_alarm:.2g}")
        if not res.sigma_theta_cycles <= self.max_sigma_cycles:
            return res.refuse(ToaStatus.LOW_SNR,
                              f"SNR too low: sigma_theta = {res.sigma_theta_cycles:.3g} cycles > "
                              f"{self.max_sigma_cycles:.3g}")
        if not self.mismatch.passes(ph, w, n, theta, alpha, res):
            return res.refuse(ToaStatus.TEMPLATE_MISMATCH, self.mismatch.reason(res))
        res.status = ToaStatus.OK
        res.reason = "ok"
        return res

    def _track(self, ph, w, n, prior_sigma_cycles, res):
        """A dwell the detection refuses, with a narrow prior: prior-aided tracking."""
        # the unrestricted fit's Fisher sigma: the expected spread of the estimate
        status = self.tracker.track(ph, w, prior_sigma_cycles, res, res.sigma_theta_cycles)
        if status != ToaStatus.TRACKED:
            return res.refuse(status, res.reason)
        res.source_counts = res.pulsed_fraction * n
        res.background_counts = (1.0 - res.pulsed_fraction) * n
        if not self.mismatch.passes(ph, w, n, res.theta_cycles, res.pulsed_fraction, res):
            return res.refuse(ToaStatus.TEMPLATE_MISMATCH, self.mismatch.reason(res))
        res.status = ToaStatus.TRACKED
        return res

    def _h_test(self, ph, w, n, hist=None):
        """de Jager's H = max_m (Z^2_m - 4 m + 4), m <= 20, from the harmonic sums of the phases
        (or, for a histogram of bin centres, from its FFT: the same sums up to a phase factor)."""
        if hist is not None:
            power = np.abs(np.fft.rfft(hist)[1:H_TEST_HARMONICS + 1]) ** 2
        else:
            z1 = np.exp(2j * np.pi * ph)
            zk = z1.copy()
            power = np.empty(H_TEST_HARMONICS)
            for k in range(H_TEST_HARMONICS):
                if w is None:
                    s = zk.sum()
                    power[k] = s.real * s.real + s.imag * s.imag
                else:
                    sr, si = w @ zk.view(np.float64).reshape(-1, 2)
                    power[k] = sr * sr + si * si
                if k + 1 < H_TEST_HARMONICS:
                    zk *= z1
        m = np.arange(1, H_TEST_HARMONICS + 1)
        return float(np.max(2.0 / n * np.cumsum(power) - 4.0 * m + 4.0))

    def _loglike(self, ph, w, theta, alpha, derivs):
        # the arrays' own any/sum: the reductions np.any/np.sum run, without their wrappers
        # (called ~15 times a dwell)
        u = ph - theta
        tpl = self.template
        pos = tpl.position(u)
        f = tpl.evaluate_at(pos)
        g = (1.0 - alpha) + alpha * f
        if (g <= 0).any():
            return -np.inf, None, None
        wl = np.log(g) if w is None else w * np.log(g)
        ll = float(wl.sum())
        if not derivs:
            return ll, None, None
        df, d2f = tpl.derivatives_at(pos)
        ww = 1.0 if w is None else w
        ig = 1.0 / g
        fm1 = f - 1.0
        # d/dtheta of f(u) is -f'(u)
        grad = np.array([(ww * (-alpha * df) * ig).sum(), (ww * fm1 * ig).sum()])
        ig2 = ig * ig
        h_tt = (ww * (alpha * d2f * ig - (alpha * df) ** 2 * ig2)).sum()
        h_ta = (ww * (-df) * ig2).sum()
        h_aa = -(ww * fm1 * fm1 * ig2).sum()
        return ll, grad, np.array([[h_tt, h_ta], [h_ta, h_aa]])

    def _maximise(self, ph, w, n):
        m = self.n_coarse_bins
        idx = (ph * m).astype(np.int64)
        np.minimum(idx, m - 1, out=idx)
        hist = np.bincount(idx, weights=w, minlength=m)
        hs = np.fft.rfft(hist)
        best = (-np.inf, 0.0, 0.0)
        # The coarse histogram rounds phases down by up to one bin: centre the grid on bin middles.
        for a, logg_conj_fft in zip(self._alpha_grid, self._coarse_logg_conj_fft):
            # L(theta_j) = sum_i hist_i log g(phi_i - theta_j): circular cross-correlation
            corr = np.fft.irfft(hs * logg_conj_fft, m)
            j = int(np.argmax(corr))
            if corr[j] > best[0]:
                best = (float(corr[j]), (j + 0.5) / m, float(a))
        theta, alpha = best[1], best[2]
        ll, _, _ = self._loglike(ph, w, theta, alpha, False)
        ok = False
        for _ in range(60):
            ll, grad, hess = self._loglike(ph, w, theta, alpha, True)
            if grad is None:
                break
            # Newton step on the concave part; gradient ascent with a safe scale otherwise
            det = hess[0, 0] * hess[1, 1] - hess[0, 1] ** 2
            if (alpha >= self._alpha_max and grad[1] > 0) or (alpha <= 0.0 and grad[1] < 0):
                # alpha held on its bound: a step in theta alone (the coupled Newton step,
                # clipped at the bound, need not ascend in theta)
                step = np.array([-grad[0] / hess[0, 0] if hess[0, 0] < 0 else
                                 grad[0] / max(abs(hess[0, 0]), n), 0.0])
            elif hess[0, 0] < 0 and hess[1, 1] < 0 and det > 0:
                step = -np.array([hess[1, 1] * grad[0] - hess[0, 1] * grad[1],
                                  -hess[0, 1] * grad[0] + hess[0, 0] * grad[1]]) / det
            else:
                step = np.array([grad[0] / max(abs(hess[0, 0]), n),
                                 grad[1] / max(abs(hess[1, 1]), n)])
            step[0] = max(-0.5 / m * 4, min(0.5 / m * 4, step[0]))
            t = 1.0
            accepted = False
            for _ in range(30):
                a_new = min(max(alpha + t * step[1], 0.0), self._alpha_max)
                th_new = theta + t * step[0]
                ll_new, _, _ = self._loglike(ph, w, th_new, a_new, False)
                if ll_new >= ll - 1e-12 * abs(ll):
                    accepted = True
                    break
                t *= 0.5
            if not accepted:
                ok = True   # no ascent direction left: at the maximum to rounding
                break
            d_theta = abs(th_new - theta)
            d_ll = ll_new - ll
            theta, alpha = th_new, a_new
            # The tabulated template makes the likelihood piecewise smooth: stop on a vanishing
            # gain as well as on a vanishing step.
            if (d_theta < 1e-10 and abs(t * step[1]) < 1e-10) or d_ll < 1e-9:
                ok = True
                break
        ll_max, _, _ = self._loglike(ph, w, theta, alpha, False)
        theta = theta - math.floor(theta + 0.5)          # [-0.5, 0.5)
        return theta, alpha, ll_max, ok
