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
freedom and non-centrality (2 / N) sum_k<=m |N_s c_k|^2 (Buccheri et al. 1983), but the max over
m has no closed form: max_m P(Z^2_m >= H_min + 4 m - 4) is only a lower bound, loose at ~10
source photons (B1821-24 in a 2.5e4 s dwell: 0.08 against 0.21). The chance of detection is
therefore the fraction of simulated dwells (Poisson counts at the expected means, source phases
from the template, background uniform; 20 000 per (template, counts), seeded from them, cached)
whose H, computed as the flight computes it, reaches H_min; the bound stands where it already
exceeds 1 - 1e-6. The LOW_SNR refusal is taken at the expected sigma (the fitted pulsed
fraction's scatter is not represented), the template-mismatch test not at all. Where detection
is not certain the analysis's TOA model `estimator` (not the default) replaces both, sigma and
acceptance, by the flight estimator's own behaviour on simulated dwells (`sim.analysis.lincov_toa_errors`): at ~10
source photons its stated sigma is well below this Fisher sigma and its actual error above the
stated one.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from flightnav.toa import H_TEST_HARMONICS, ToaEstimator

_DEFAULTS = inspect.signature(ToaEstimator.__init__).parameters
MAX_FALSE_ALARM = float(_DEFAULTS["max_false_alarm"].default)      # the flight's defaults
MAX_SIGMA_CYCLES = float(_DEFAULTS["max_sigma_cycles"].default)
_SIM_VERSION = 1                     # bump when simulated_h_values changes (the cache key)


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


H_TRIALS = 20_000       # simulated dwells per (template, counts): binomial sd <= 0.0036
_H_CACHE: dict = {}
H_CACHE_SUBDIR = "lincov_h_test"     # under the disk cache root (a benchmark's cold run moves it)


def detection_lower_bound(template, n_src: float, n_bkg: float,
                          max_false_alarm: float = MAX_FALSE_ALARM) -> float:
    """max_m P(Z^2_m >= H_min + 4 m - 4): a lower bound on P(H >= H_min) (the former estimate,
    loose at ~10 source photons where several m contribute)."""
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


def simulated_h_values(template, n_src: float, n_bkg: float, trials: int, rng) -> np.ndarray:
    """The flight's H statistic (`ToaEstimator._h_test`: H = max_m (Z^2_m - 4 m + 4), m <= 20,
    on the event phases) of `trials` dwells: Poisson source counts at mean n_src with phases drawn
    from the template (its table's bins by their integrals, uniform inside a bin), Poisson
    background at mean n_bkg uniform in phase. Vectorised over the dwells."""
    ns = rng.poisson(n_src, trials)
    nb = rng.poisson(n_bkg, trials)
    tot = ns + nb
    owner = np.repeat(np.arange(trials), tot)
    ph = rng.random(owner.size)
    # the first ns of each dwell's events are the source's: by their bins' integrals
    start = np.concatenate(([0], np.cumsum(tot)[:-1]))
    rank = np.arange(owner.size) - start[owner]
    src = rank < ns[owner]
    mt = template.n_table
    probs = np.maximum(template.bin_means(0.0, mt), 0.0)
    probs /= probs.sum()
    k = rng.choice(mt, size=int(src.sum()), p=probs)
    ph[src] = (k + ph[src]) / mt
    z1 = np.exp(2j * np.pi * ph)
    zk = z1.copy()
    power = np.empty((H_TEST_HARMONICS, trials))
    for h in range(H_TEST_HARMONICS):
        sr = np.bincount(owner, weights=zk.real, minlength=trials)
        si = np.bincount(owner, weights=zk.imag, minlength=trials)
        power[h] = sr * sr + si * si
        if h + 1 < H_TEST_HARMONICS:
            zk *= z1
    m = np.arange(1, H_TEST_HARMONICS + 1)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        hval = np.max(2.0 / tot * np.cumsum(power, axis=0) - 4.0 * m + 4.0, axis=0)
    return np.where(tot > 0, hval, 0.0)


def detection_probability(template, n_src: float, n_bkg: float,
                          max_false_alarm: float = MAX_FALSE_ALARM,
                          trials: int = H_TRIALS) -> float:
    """P(the flight's H-test detects the pulse at its false-alarm limit) at the expected counts.

    Where the analytic lower bound already exceeds 1 - 1e-6 it is the answer (to 1e-6, below
    the simulation's resolution 1 / trials: the bright pulsars, costly to simulate); else the
    fraction of `trials` simulated dwells (`simulated_h_values`, seeded from the template and
    the counts: the same answer every time) whose H exceeds -ln(max_false_alarm) / 0.4, kept in
    this process and on disk (`$XNAV_CACHE_DIR/lincov_h_test`): binomial error
    sqrt(p (1 - p) / trials), <= 0.0036 at the default 20 000."""
    lb = detection_lower_bound(template, n_src, n_bkg, max_false_alarm)
    if not n_src > 0 or lb >= 1.0 - 1e-6:
        return lb
    from sim.truth import disk_cache as dc

    key = dc.digest(template.bin_means(0.0, template.n_table).tobytes(), float(n_src),
                    float(n_bkg), float(max_false_alarm), int(trials), H_TEST_HARMONICS,
                    _SIM_VERSION)
    if key in _H_CACHE:
        return _H_CACHE[key]
    path = dc.cache_root() / H_CACHE_SUBDIR / f"{key}.txt"
    try:
        p = float(path.read_text())
    except (OSError, ValueError):
        rng = np.random.default_rng(int(key[:15], 16))
        h_min = -math.log(max_false_alarm) / 0.4
        p = float(np.mean(simulated_h_values(template, n_src, n_bkg, trials, rng) >= h_min))
        try:
            dc.write_atomic(path, repr(p).encode())
        except OSError:
            pass
    _H_CACHE[key] = p
    return p


def detection_certain(template, n_src: float, n_bkg: float) -> bool:
    """The analytic bound already exceeds 1 - 1e-6: where `detection_probability` does not
    simulate (and `sim.analysis.lincov_toa_errors` does not either: the Fisher sigma stands)."""
    return detection_lower_bound(template, n_src, n_bkg) >= 1.0 - 1e-6


class ExpectedToa:
    """Per pulsar: the expected TOA sigma (s) and detection probability of a full dwell, and
    `errors[i]`: None (the Fisher sigma), or with the TOA model "estimator", where detection is
    not certain, the flight estimator's simulated errors (set by
    `sim.analysis.lincov_toa_errors.faint_dwell_errors`, which builds on this module)."""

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
        self.errors = [None] * len(self.n_src)
