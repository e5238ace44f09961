"""Simulated TOA statistics through the real flight TOA code (`xnav toa`, the paper's Table 1).

`simulate_toa(pulsar_name, tobs_s, trials, instrument, seed)` runs `trials` dwells of `tobs_s`
and returns the `xnav toa --json` record:

    pulsar, tobs_s, trials, instrument, mode, inputs, source_counts_mean,
    background_counts_mean, range_error_km_simulated (1-sigma over the accepted trials, about the
    truth), bias_km, range_error_km_fisher (expected Fisher bound at the mean counts),
    range_error_km_analytic (docs/physics.md section 4), detection_rate (share of trials accepted by
    the flight code's detection and SNR tests), status_counts.

Two modes:
- 'events': the full chain. The fake instrument generates photon events along a static craft
  at 1 AU (the truth trajectory), time-tags them on an ideal clock; the flight code
  (`flightnav.toa`) barycentres, folds with its phase predictor and estimates. The truth offset
  is zero: the navigator's estimate equals the truth, so every dt is an error.
- 'binned': statistically the same for large counts: Poisson counts in the estimator's fine
  phase bins (2^14, far narrower than any pulse) around a random true offset, estimated by the
  same likelihood code (`ToaEstimator.estimate_histogram`). Used for bright sources.
'auto' picks 'events' when a trial has fewer than 2e5 expected events.

Inputs: 'table1' (default) uses the effective fluxes of sim/data/xray_inputs.toml, inferred from
the analytic focusing column of Table 1 only; 'catalogue' uses the public catalogue values.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from scipy.optimize import brentq

from ephemeris.constants import AU_M, C_MPS
from ephemeris.planets import default_de421
from ephemeris.pulsars import get_pulsar, load_catalogue
from ephemeris.timescales import utc_to_mission
from flightnav.status import ToaStatus, name_of
from flightnav.toa import DwellContext, PulseTemplate, ToaEstimator
from sim.analysis.range_error import range_error_km
from sim.truth.instrument import FocusingInstrument, TrueClock, generate_dwell, make_instrument
from sim.truth.kinematics import LinearTrajectory
from sim.truth.xray_sources import load_xray_inputs, pulsar_inputs

EPOCH_UTC = "2027-01-01T00:00:00"
AUTO_EVENTS_MAX = 200_000


def derive_effective_fluxes(column_km=None) -> dict:
    """Recompute the effective fluxes of the TOML from the analytic focusing column (for the
    pulsars whose source is that inference)."""
    recs = load_xray_inputs()
    bkg = FocusingInstrument().background_ph_cm2_s()
    out = {}
    for name, psr in load_catalogue().items():
        rec = recs[name]
        if not rec["source"].startswith("T1-AF"):
            continue  # literature inputs (J0437-4715): nothing to infer
        target = rec["paper_af_km"] if column_km is None else column_km[name]
        w = rec["width_ms"] * 1e-3

        def f(fx):
            return math.log(range_error_km(fx, rec["pulsed_fraction"], w, psr.period_s, 50.0,
                                           5e3, bkg) / target)
        out[name] = float(brentq(f, 1e-12, 1e3, xtol=1e-18, rtol=1e-12))
    return out


def _static_context(pulsar, tobs_s):
    """A static craft at 1 AU (on the ecliptic, 90 deg from the pulsar's longitude)."""
    t_start = utc_to_mission(EPOCH_UTC)
    t0_s = float(t_start.to_seconds())
    r0 = np.array([0.0, AU_M, 0.0])
    traj = LinearTrajectory(r0, np.zeros(3), t0_s, t0_s + tobs_s + 10.0, node_step_s=3600.0)
    return t_start, traj


def analytic_range_error_km(pulsar, tobs_s, instrument_name="focusing", inputs="table1"):
    inst = make_instrument(instrument_name)
    p = pulsar_inputs(pulsar, inputs)
    return float(range_error_km(p["flux_ph_cm2_s"], p["pulsed_fraction_analytic"], p["width_s"],
                                pulsar.period_s, inst.effective_area_cm2, tobs_s,
                                inst.background_ph_cm2_s()))


def simulate_toa(pulsar_name: str, tobs_s: float, trials: int, instrument: str = "focusing",
                 seed: int = 0, mode: str = "auto", inputs: str = "table1", progress=None) -> dict:
    """Monte Carlo of `trials` dwells through the flight TOA estimator (see module docstring).

    `progress`, if given, is called as progress(done, total) after each trial.
    """
    if not (tobs_s > 0 and math.isfinite(tobs_s)):
        raise ValueError(f"tobs_s must be a positive number of seconds, got {tobs_s!r}")
    if int(trials) < 1:
        raise ValueError(f"trials must be >= 1, got {trials!r}")
    if mode not in ("auto", "events", "binned"):
        raise ValueError(f"unknown mode {mode!r}: expected 'auto', 'events' or 'binned'")
    trials = int(trials)
    psr = get_pulsar(pulsar_name)
    inst = make_instrument(instrument)
    p = pulsar_inputs(psr, inputs)
    area = inst.effective_area_cm2
    mean_src = p["flux_ph_cm2_s"] * p["pulsed_fraction"] * area * tobs_s
    mean_bkg = (inst.background_ph_cm2_s() + p["flux_ph_cm2_s"] * (1 - p["pulsed_fraction"])) \
        * area * tobs_s
    if mode == "auto":
        mode = "events" if mean_src + mean_bkg <= AUTO_EVENTS_MAX else "binned"
    rng = np.random.default_rng(seed)
    template = PulseTemplate(psr.profile.evaluate(np.arange(4096) / 4096.0))
    max_events = int(mean_src + mean_bkg + 10 * math.sqrt(mean_src + mean_bkg) + 100)
    est = ToaEstimator(template, max_events=max_events if mode == "events" else 16)
    period = psr.period_s
    dts = np.full(trials, np.nan)
    status = np.zeros(trials, dtype=np.int64)
    n_src = np.zeros(trials)
    n_bkg = np.zeros(trials)
    if mode == "events":
        runner = _EventsRunner(psr, inst, p, tobs_s, est)
        for k in range(trials):
            res, ns, nb = runner.trial(rng)
            status[k] = res.status
            n_src[k], n_bkg[k] = ns, nb
            # the ML offset exists for refused dwells too (not detected, low SNR): it is the
            # estimator's output, which the flight code declines to use
            if math.isfinite(res.theta_cycles):
                d = res.theta_cycles
                dts[k] = (d - math.floor(d + 0.5)) / runner.frequency_hz
            if progress:
                progress(k + 1, trials)
    else:
        runner = _BinnedRunner(psr, est, mean_src, mean_bkg)
        for k in range(trials):
            res, ns, nb, theta_true = runner.trial(rng)
            status[k] = res.status
            n_src[k], n_bkg[k] = ns, nb
            if math.isfinite(res.theta_cycles):
                d = res.theta_cycles - theta_true
                dts[k] = (d - math.floor(d + 0.5)) * period
            if progress:
                progress(k + 1, trials)
    ok = status == ToaStatus.OK
    n_ok = int(np.count_nonzero(ok))
    est_ok = np.isfinite(dts)
    fis = template.fisher_cycles2(mean_src + mean_bkg, mean_src / (mean_src + mean_bkg))
    det = fis[0, 0] * fis[1, 1] - fis[0, 1] ** 2
    sigma_fisher_s = math.sqrt(fis[1, 1] / det) * period if det > 0 else float("inf")
    # 1-sigma as the radius holding 68.27% of the errors: at low counts the error distribution
    # has wide tails (wrong peak, interpulse) that an RMS would be all about.
    sigma_all, rms_all, bias_all = _spread(dts[est_ok])
    sigma_ok, rms_ok, bias_ok = _spread(dts[ok])
    names, counts = np.unique(status, return_counts=True)
    return {
        "pulsar": psr.name,
        "tobs_s": float(tobs_s),
        "trials": trials,
        "instrument": instrument,
        "mode": mode,
        "inputs": inputs,
        "source_counts_mean": float(np.mean(n_src)),
        "background_counts_mean": float(np.mean(n_bkg)),
        "range_error_km_simulated": _finite(C_MPS * sigma_all / 1e3),
        "range_error_km_rms": _finite(C_MPS * rms_all / 1e3),
        "bias_km": _finite(C_MPS * bias_all / 1e3),
        "range_error_km_accepted": _finite(C_MPS * sigma_ok / 1e3),
        "range_error_km_rms_accepted": _finite(C_MPS * rms_ok / 1e3),
        "bias_km_accepted": _finite(C_MPS * bias_ok / 1e3),
        "estimate_rate": int(np.count_nonzero(est_ok)) / trials,
        "range_error_km_fisher": _finite(C_MPS * sigma_fisher_s / 1e3),
        "range_error_km_analytic": analytic_range_error_km(psr, tobs_s, instrument, inputs),
        "detection_rate": n_ok / trials,
        "status_counts": {name_of(ToaStatus(int(s))): int(c) for s, c in zip(names, counts)},
    }


def _spread(dts):
    """(68.27% radius, RMS, median) of timing errors (s); NaN for none."""
    n = dts.shape[0]
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    sigma1 = float(np.quantile(np.abs(dts), 0.6827))
    rms = float(np.sqrt(np.mean(dts ** 2)))
    bias = float(np.median(dts)) if n > 2 else float(np.mean(dts))
    return sigma1, rms, bias


def _finite(x):
    return float(x) if math.isfinite(x) else None


class _EventsRunner:
    """One dwell per trial: fake instrument -> events -> flight barycentring and estimation."""

    def __init__(self, psr, inst, p, tobs_s, est):
        self.psr, self.inst, self.p, self.tobs_s, self.est = psr, inst, p, tobs_s, est
        self.t_start, self.traj = _static_context(psr, tobs_s)
        self.eph = default_de421()
        self.clock = TrueClock(np.random.default_rng(0), tobs_s + 10.0)
        t0s = float(self.t_start.to_seconds())
        self.sun = lambda ts: self.eph.posvel("sun", ts)[0]
        rate = float(self.traj.rate(np.array(t0s + 0.5 * tobs_s)))
        span_ns = int(math.ceil(tobs_s * 1e9)) + 1000

        def positions(offsets):
            ts = t0s + np.asarray(offsets)
            return self.traj.state(ts)[0], self.sun(ts)
        # framed as the navigator does: the direction moved by the proper motion to mid-dwell
        n_mid = psr.direction_icrf(t0s + 0.5 * tobs_s)
        self.ctx = DwellContext(self.t_start, 0, span_ns, 0.0, 0.0, 0.0, rate, positions,
                                n_mid, psr.distance_m, psr.timing_model)
        if self.ctx.status != 0:
            raise RuntimeError(f"dwell context for {psr.name}: {self.ctx.reason}")
        self.frequency_hz = float(self.ctx.predictor.frequency_ssb_hz)

    def trial(self, rng):
        dw = generate_dwell(rng, self.inst, self.psr, self.psr.timing_model, self.traj,
                            self.t_start, self.tobs_s, self.t_start, self.clock,
                            self.p["flux_ph_cm2_s"], self.p["pulsed_fraction"],
                            sun_position=self.sun)
        res = self.est.estimate_dwell(dw.events["clock_ns"], self.ctx)
        return res, dw.n_source, dw.n_background


class _BinnedRunner:
    """Poisson counts in the estimator's fine phase bins around a random true offset."""

    def __init__(self, psr, est, mean_src, mean_bkg):
        self.est = est
        self.m = est.n_fine_bins
        fine = 65536
        grid = (np.arange(fine) + 0.5) / fine
        f = np.maximum(psr.profile.evaluate(grid), 0.0)
        self.cdf_x = np.arange(fine + 1) / fine
        self.cdf = np.concatenate([[0.0], np.cumsum(f)])
        self.cdf /= self.cdf[-1]
        self.edges = np.arange(self.m + 1) / self.m
        self.mean_src, self.mean_bkg = mean_src, mean_bkg

    def _cdf(self, x):
        whole = np.floor(x)
        return whole + np.interp(x - whole, self.cdf_x, self.cdf)

    def trial(self, rng):
        theta = float(rng.uniform(-0.5, 0.5))
        p = np.diff(self._cdf(self.edges - theta))
        np.maximum(p, 0.0, out=p)
        p *= self.mean_src / p.sum()
        src = rng.poisson(p)
        bkg = rng.poisson(self.mean_bkg / self.m, self.m)
        ns, nb = int(src.sum()), int(bkg.sum())
        counts = (src + bkg).astype(np.float64)
        res = self.est.estimate_histogram(counts)
        return res, ns, nb, theta


def progress_printer(label: str, stream=None):
    """A progress callback writing a carriage-return line to stderr."""
    stream = stream if stream is not None else sys.stderr

    def cb(done, total):
        if total >= 20 and (done == total or done % max(1, total // 50) == 0):
            stream.write(f"\r{label}: {done}/{total} trials")
            if done == total:
                stream.write("\n")
            stream.flush()
    return cb
