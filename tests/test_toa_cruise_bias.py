"""The TOA estimator's signed bias at the cruise's counts per dwell (docs/physics.md section 12).

The maximum-likelihood phase of an asymmetric template is biased at order 1/N; at the default
cruise's few hundred to few thousand events per 5e4 s dwell that could be a few hundredths of a
sigma, the size of the innovation bias once seen on the cruise's seeds 1-6. Reference
(independent of the flight template code): phases drawn by inverse CDF of the catalogue's
analytic profile on a 65536-point grid (numpy), around a random true offset; the estimator's
error over its own Fisher sigma must average to zero within 3.5 standard errors.
"""

import math

import numpy as np
import pytest
from scipy.stats import binom

from ephemeris.pulsars import get_pulsar
from flightnav.status import ToaStatus
from flightnav.toa import PulseTemplate, ToaEstimator
from flightnav.toa_mismatch import MISMATCH_FALSE_ALARM
from sim.truth.instrument import FocusingInstrument
from sim.truth.xray_sources import pulsar_inputs

DWELL_S = 5.0e4


def cruise_counts(psr):
    """Mean source and background counts of one 5e4 s dwell (the cruise's instrument)."""
    inst = FocusingInstrument()
    p = pulsar_inputs(psr, "table1")
    area = inst.effective_area_cm2
    n_src = p["flux_ph_cm2_s"] * p["pulsed_fraction"] * area * DWELL_S
    n_bkg = (inst.background_ph_cm2_s() + p["flux_ph_cm2_s"] * (1 - p["pulsed_fraction"])) \
        * area * DWELL_S
    return n_src, n_bkg


@pytest.mark.slow
@pytest.mark.parametrize("name, trials", [("B1937+21", 5000), ("J0437-4715", 3000)])
def test_signed_bias_at_cruise_counts_is_below_3p5_standard_errors(name, trials):
    psr = get_pulsar(name)
    n_src, n_bkg = cruise_counts(psr)
    grid = (np.arange(65536) + 0.5) / 65536
    cdf = np.concatenate([[0.0], np.cumsum(psr.profile.evaluate(grid, exact=True))])
    cdf /= cdf[-1]
    edges = np.arange(65537) / 65536
    est = ToaEstimator(PulseTemplate.from_profile(psr.profile), max_events=int(3 * (n_src + n_bkg)))
    rng = np.random.default_rng(20261216)
    u, mismatches = [], 0
    for _ in range(trials):
        theta = rng.uniform(-0.5, 0.5)
        src = np.interp(rng.random(rng.poisson(n_src)), cdf, edges) + theta
        res = est.estimate_phases(np.concatenate([src, rng.random(rng.poisson(n_bkg))]))
        if res.ok:
            d = res.theta_cycles - theta
            u.append((d - math.floor(d + 0.5)) / res.sigma_theta_cycles)
        else:
            mismatches += res.status == ToaStatus.TEMPLATE_MISMATCH
    u = np.array(u)
    # bright enough: every dwell detected; the only refusals are the template test's false
    # alarms, at its stated probability (binomial bound at 1e-4, scipy.stats)
    assert u.size + mismatches == trials
    assert mismatches <= binom.ppf(1 - 1e-4, trials, MISMATCH_FALSE_ALARM)
    se = np.std(u, ddof=1) / math.sqrt(u.size)
    assert abs(np.mean(u)) < 3.5 * se, f"mean error {np.mean(u):+.4f} sigma +- {se:.4f}"
    assert 0.9 < np.std(u) < 1.1                     # the Fisher sigma is the spread
