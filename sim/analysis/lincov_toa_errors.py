"""The flight TOA estimator's actual error on faint dwells, and the R it states there.

At a few tens of source photons or fewer (B1821-24: ~21 a default dwell, ~10.5 in 2.5e4 s) the
flight's ML estimate (`flightnav.toa.ToaEstimator`) is not the Gaussian of Fisher variance that
`sim.analysis.lincov_toa` assumes: the dwells it accepts are a selected subset (those with
upward count fluctuations, whose fitted pulsed fraction is high), so the sigma it states - the
R the flight filter uses - is below the Fisher sigma at the expected counts, while its actual
error is wider than that stated sigma, and ~1 % of the accepted dwells lock on the wrong part of
the profile (errors of 0.1-0.5 cycle) which the filter's innovation gate then refuses. This
module measures it: `trials` dwells simulated at the expected counts (Poisson source counts, source
phases drawn from the template's table by the bins' integrals at a uniformly random true offset,
Poisson background uniform in phase) and estimated by the flight's `ToaEstimator` itself
(`estimate_phases`, the path the flight's `estimate_dwell` takes after folding; no prior-aided
tracking, off by default in flight); of each accepted dwell the phase error (estimate - true
offset, wrapped, cycles) and the stated sigma (cycles) are kept, seeded from the inputs and cached
on disk (`$XNAV_CACHE_DIR/lincov_toa_errors`).

`dwell_noise` turns the samples into what one dwell contributes to the analysis at the filter's
state (`sim.analysis.lincov`): the chance q_i that the flight's gate (NIS = y^2 / (H P H' + R_i)
against the chi-square quantile) passes sample i, with y = v_i + u and u the true prediction
error (Gaussian, H P_true H' plus the other true noise), then, in the expected-information form
the analysis already uses for the detection probability (the update takes R / p), with E_q the
mean over the accepted samples weighted by q_i:

    p   = (number of accepted samples / trials) E_q[1]      (estimator and gate)
    R_f = 1 / E_q[1 / R_i]                                  (the filter's mean information)
    R_v = E_q[v_i^2 / R_i^2] / E_q[1 / R_i]^2               (the error of the 1/R_i-weighted mean)

with R_i = (c s_i / F0)^2 + R_other the R the flight filter states for the dwell and
v_i = c e_i / F0 its actual error (plus the other true noise's variance): the filter weighs each
dwell by 1 / R_i, so its estimate from many dwells has the error variance of the weighted mean,
and where the error is what the estimator states (E[v^2 | s] = R(s)) R_v = R_f: the true
covariance then equals the filter's, as in the Gaussian analysis. At high counts s_i and e_i's
spread agree with the Fisher sigma and both reduce to the Gaussian analysis (var / Fisher 1.00
at B1937+21's 35 photons, `tests/test_lincov_toa_errors.py`); the simulation is run only where
`lincov_toa` simulates the H-test (detection not certain), elsewhere the Fisher sigma stands.
Not represented: the gate's selection of the state error u itself (its share of the true
covariance is propagated as if every gated dwell were kept or lost independently of u).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flightnav.toa import ToaEstimator
from sim.analysis.lincov_toa import MAX_FALSE_ALARM, MAX_SIGMA_CYCLES, detection_certain

ERROR_TRIALS = 20_000            # simulated dwells per (template, counts): ~30 s once, cached
ERRORS_CACHE_SUBDIR = "lincov_toa_errors"
_ERRORS_VERSION = 1              # bump when simulated_dwell_errors changes (the cache key)
_ERRORS_CACHE: dict = {}


@dataclass(frozen=True)
class EstimatorErrors:
    """The accepted dwells of `n_trials` simulated ones: their phase errors and stated sigmas."""

    error_cycles: np.ndarray         # (n_accepted,) estimate - true offset, wrapped to [-0.5, 0.5)
    stated_sigma_cycles: np.ndarray  # (n_accepted,) the estimator's sigma_theta
    n_trials: int

    @property
    def accepted_fraction(self) -> float:
        return self.error_cycles.size / self.n_trials


def simulated_dwell_errors(template, n_src: float, n_bkg: float, trials: int, rng,
                           max_false_alarm: float = MAX_FALSE_ALARM,
                           max_sigma_cycles: float = MAX_SIGMA_CYCLES) -> EstimatorErrors:
    """`trials` dwells at the expected counts estimated by the flight's `ToaEstimator`."""
    ns = rng.poisson(n_src, trials)
    nb = rng.poisson(n_bkg, trials)
    offset = rng.random(trials)
    mt = template.n_table
    probs = np.maximum(template.bin_means(0.0, mt), 0.0)
    probs /= probs.sum()
    src = (rng.choice(mt, size=int(ns.sum()), p=probs) + rng.random(int(ns.sum()))) / mt
    bkg = rng.random(int(nb.sum()))
    est = ToaEstimator(template, max_events=max(int((ns + nb).max()), 1),
                       max_false_alarm=max_false_alarm, max_sigma_cycles=max_sigma_cycles)
    err, sig = [], []
    i_s = i_b = 0
    for k in range(trials):
        ph = np.concatenate((src[i_s:i_s + ns[k]] + offset[k], bkg[i_b:i_b + nb[k]]))
        i_s += ns[k]
        i_b += nb[k]
        if ph.size == 0:
            continue
        r = est.estimate_phases(ph)
        if r.ok:
            d = r.theta_cycles - offset[k]
            err.append(d - math.floor(d + 0.5))
            sig.append(r.sigma_theta_cycles)
    return EstimatorErrors(np.array(err, float), np.array(sig, float), int(trials))


def estimator_errors(template, n_src: float, n_bkg: float,
                     trials: int = ERROR_TRIALS) -> EstimatorErrors:
    """`simulated_dwell_errors` seeded from the template and the counts (the same answer every
    time), kept in this process and on disk."""
    from sim.truth import disk_cache as dc

    key = dc.digest(template.bin_means(0.0, template.n_table).tobytes(), float(n_src),
                    float(n_bkg), MAX_FALSE_ALARM, MAX_SIGMA_CYCLES, int(trials),
                    _ERRORS_VERSION)
    if key in _ERRORS_CACHE:
        return _ERRORS_CACHE[key]
    path = dc.cache_root() / ERRORS_CACHE_SUBDIR / f"{key}.npy"
    try:
        a = np.load(path)
        out = EstimatorErrors(a[0].copy(), a[1].copy(), int(trials))
    except (OSError, ValueError, IndexError):
        out = simulated_dwell_errors(template, n_src, n_bkg, trials,
                                     np.random.default_rng(int(key[:15], 16)))
        try:
            import io

            buf = io.BytesIO()
            np.save(buf, np.vstack((out.error_cycles, out.stated_sigma_cycles)))
            dc.write_atomic(path, buf.getvalue())
        except OSError:
            pass
    _ERRORS_CACHE[key] = out
    return out


def faint_dwell_errors(toa, templates) -> list:
    """Per pulsar of `toa` (`sim.analysis.lincov_toa.ExpectedToa`): the estimator's simulated
    errors where detection is not certain, else None (the Fisher sigma stands)."""
    return [estimator_errors(t, s, b) if s > 0 and not detection_certain(t, s, b) else None
            for t, s, b in zip(templates, toa.n_src, toa.n_bkg)]


def dwell_noise(errors: EstimatorErrors, f0_hz: float, r_other_filter_m2: float,
                r_other_true_m2: float, hph_filter_m2: float, hph_true_m2: float,
                gate_threshold: float) -> tuple[float, float, float]:
    """(p, R_f, R_v) of one dwell (m^2; the analysis updates with R_f / p and R_v / p): see the
    module docstring. `gate_threshold`: the chi-square quantile the flight's gate compares the
    NIS with; hph_*: H P H' at mid of the filter's and the true covariance."""
    from scipy.special import ndtr

    n = errors.n_trials
    if errors.error_cycles.size == 0:
        return 0.0, math.inf, math.inf
    v, v2, s2 = _in_metres(errors, f0_hz)
    r_i = s2 + r_other_filter_m2
    t_i = np.sqrt(gate_threshold * (hph_filter_m2 + r_i))
    sd_u = math.sqrt(max(hph_true_m2 + r_other_true_m2, 0.0))
    q = (np.abs(v) <= t_i).astype(float)
    if sd_u > 0:
        # the normal tails are below 1e-15 beyond 8 sd: only the samples near the gate's edge
        near = np.abs(np.abs(v) - t_i) < 8.0 * sd_u
        vn, tn = v[near], t_i[near]
        q[near] = ndtr((tn - vn) / sd_u) - ndtr((-tn - vn) / sd_u)
    p = float(q.sum()) / n
    if not p > 0:
        return 0.0, math.inf, math.inf
    w = q / r_i                                       # the flight's weight of each dwell
    mean_inv_r = float(w.sum() / q.sum())
    r_f = 1.0 / mean_inv_r
    r_v = float(np.sum(w / r_i * (v2 + r_other_true_m2)) / q.sum()) / mean_inv_r ** 2
    return p, r_f, r_v


_METRES: dict = {}


def _in_metres(errors: EstimatorErrors, f0_hz: float):
    """(v, v^2, s^2) of the samples in metres of range at F0 (kept: one per pulsar a run)."""
    key = (id(errors), float(f0_hz))
    hit = _METRES.get(key)
    if hit is None or hit[0] is not errors:
        m_per_cycle = 299_792_458.0 / f0_hz
        v = errors.error_cycles * m_per_cycle
        hit = (errors, v, v * v, (errors.stated_sigma_cycles * m_per_cycle) ** 2)
        _METRES[key] = hit
    return hit[1:]
