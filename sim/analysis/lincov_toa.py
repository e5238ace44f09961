"""The expected TOA of one dwell: its variance from the Fisher information, its chance of detection.

The flight's TOA estimator (`flightnav.toa.ToaEstimator`) states for each dwell the Fisher sigma
of the phase offset, marginal over the pulsed fraction, from its template at the fitted pulsed
fraction and the dwell's count (`PulseTemplate.fisher_cycles2`). With no photons, the same
template at the expected source and background counts gives the expected sigma (the Cramer-Rao
bound the ML estimate reaches at these counts: `benchmarks/toa.py`, variance / Fisher 0.996).

Detection: the estimator refuses a dwell whose H-test false-alarm probability exp(-0.4 H)
exceeds its `max_false_alarm` (de Jager & Buesching 2010), and one whose sigma exceeds
`max_sigma_cycles`. H = max_m (Z^2_m - 4 m + 4); with N counts of which N_s pulsed from a
template with Fourier coefficients c_k, Z^2_m is non-central chi-square with 2 m degrees of
freedom and non-centrality (2 / N) sum_k<=m |N_s c_k|^2 (Buccheri et al. 1983). The chance of
detection is taken as max_m P(Z^2_m >= H_min + 4 m - 4), a lower bound on P(H >= H_min) that
is tight when one m dominates (B1821-24's ~20 source photons: the dwell that decides).
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from flightnav.toa import H_TEST_HARMONICS, ToaEstimator

_DEFAULTS = inspect.signature(ToaEstimator.__init__).parameters
MAX_FALSE_ALARM = float(_DEFAULTS["max_false_alarm"].default)      # the flight's defaults
MAX_SIGMA_CYCLES = float(_DEFAULTS["max_sigma_cycles"].default)


def fisher_sigma_cycles(template, n_src: float, n_bkg: float) -> float:
    """sqrt([I^-1]_theta,theta) of (theta, a) at the expected counts (cycles); inf if none."""
    n = n_src + n_bkg
    if not (n_src > 0 and n > 0):
        return math.inf
    fis = template.fisher_cycles2(n, n_src / n)
    det = fis[0, 0] * fis[1, 1] - fis[0, 1] ** 2
    if not (det > 0 and fis[1, 1] > 0):
        return math.inf
    return math.sqrt(fis[1, 1] / det)


def detection_probability(template, n_src: float, n_bkg: float,
                          max_false_alarm: float = MAX_FALSE_ALARM) -> float:
    """P(the H-test detects the pulse at the flight's false-alarm limit), lower bound."""
    # lazy: scipy.special ~30 ms, only when a dwell is evaluated
    from scipy.special import chndtr

    n = n_src + n_bkg
    if not (n_src > 0 and n > 0):
        return 0.0
    h_min = -math.log(max_false_alarm) / 0.4
    c2 = np.abs(np.asarray(template.harmonics[:H_TEST_HARMONICS])) ** 2
    lam = 2.0 / n * n_src ** 2 * np.cumsum(c2)
    m = np.arange(1, lam.size + 1)
    p = 1.0 - chndtr(h_min + 4.0 * m - 4.0, 2.0 * m, lam)
    return float(np.clip(np.max(p), 0.0, 1.0))


class ExpectedToa:
    """Per pulsar: the expected TOA sigma (s) and detection probability of a full dwell."""

    def __init__(self, templates, rate_src_hz, rate_bkg_hz, f0_hz, dwell_s: float):
        self.n_src = np.asarray(rate_src_hz, float) * dwell_s
        self.n_bkg = np.asarray(rate_bkg_hz, float) * dwell_s
        self.sigma_cycles = np.array([fisher_sigma_cycles(t, s, b) for t, s, b
                                      in zip(templates, self.n_src, self.n_bkg)])
        self.sigma_s = self.sigma_cycles / np.asarray(f0_hz, float)
        self.p_detect = np.array([detection_probability(t, s, b) for t, s, b
                                  in zip(templates, self.n_src, self.n_bkg)])
        # a sigma beyond the estimator's limit is refused, whatever the detection
        self.p_detect[~(self.sigma_cycles <= MAX_SIGMA_CYCLES)] = 0.0
