"""A small, fully pulsed dwell: the ML estimate is the likelihood's maximum, found by scipy.

With 20 photons from a narrow pulse the pulsed fraction sits on its bound (alpha_max) and the
Newton step, clipped there, can leave no ascent direction in theta: the estimator must then
stop where it is (at the maximum to rounding) and report it, not fail the fit. The oracle is
scipy's bounded L-BFGS-B, started from the best point of a dense (theta, alpha) grid, on the
unbinned Poisson-mixture log-likelihood sum log((1 - alpha) + alpha f(phase - theta)) written
here from its definition. Tolerances: theta within 0.01 of the estimate's own sigma, hence the
log-likelihood within 0.5 * 0.01**2 = 5e-5 of scipy's (the likelihood is piecewise smooth, the
estimator stops on a vanishing gain). Before the alpha-bound step (flightnav/toa.py) the estimate
stayed on the coarse grid, 0.1-0.2 sigma and 0.005-0.02 of log-likelihood short, on seeds 6 and
26 (two of the 40 tried whose dwell took that path).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from flightnav.pulse_template import PulseTemplate
from flightnav.toa import ToaEstimator, ToaStatus

WIDTH_CYCLES = 0.02
N_PHOTONS = 20


def _template():
    def f(p):
        return 0.001 + np.exp(-0.5 * ((((p - 0.3) + 0.5) % 1) - 0.5) ** 2 / WIDTH_CYCLES**2)
    return PulseTemplate.from_function(f)


def _loglike(tpl, ph, theta, alpha):
    return float(np.sum(np.log((1.0 - alpha) + alpha * tpl.evaluate(ph - theta))))


@pytest.mark.parametrize("seed", [6, 26])
def test_small_pulsed_dwell_estimate_is_the_likelihood_maximum(seed):
    tpl = _template()
    est = ToaEstimator(tpl, max_events=1000)
    rng = np.random.default_rng(seed)
    ph = (0.3 + rng.normal(0.0, WIDTH_CYCLES, N_PHOTONS)) % 1.0
    res = est.estimate_phases(ph)
    assert res.status == ToaStatus.OK, res.reason
    a_max = est._alpha_max
    assert 0.0 <= res.pulsed_fraction <= a_max
    got = _loglike(tpl, ph, res.theta_cycles, res.pulsed_fraction)
    assert abs(got - res.log_likelihood_ratio) < 1e-9

    thetas = np.linspace(-0.5, 0.5, 4001)
    alphas = np.linspace(0.0, a_max, 41)
    grid = np.array([[_loglike(tpl, ph, t, a) for a in alphas] for t in thetas])
    i, j = np.unravel_index(np.argmax(grid), grid.shape)
    opt = minimize(lambda v: -_loglike(tpl, ph, v[0], v[1]), [thetas[i], alphas[j]],
                   method="L-BFGS-B", bounds=[(-0.5, 0.5), (0.0, a_max)],
                   options={"ftol": 1e-15, "gtol": 1e-12})
    best = max(-opt.fun, grid[i, j])
    assert got >= best - 5e-5, (got, best)
    # the same maximum, not merely as high: within a hundredth of the estimate's own sigma
    assert abs(res.theta_cycles - opt.x[0]) < 0.01 * res.sigma_theta_cycles


class _DerivativeDisagrees(PulseTemplate):
    """A template whose f' table disagrees with its f (negated): the Newton step points
    downhill in theta and the line search can accept no step."""

    def derivative(self, phase):
        return -super().derivative(phase)


@pytest.mark.parametrize(("n_photons", "seed"), [(20, 0), (200, 0)])
def test_a_line_search_without_ascent_ends_the_fit_at_its_point(n_photons, seed):
    """The guard of `_maximise`: no ascent left stops the fit where it is, reported (status OK,
    its own log-likelihood), neither a crash nor a spurious FIT_FAILED. (20, 0) and (200, 0)
    take that path (checked by turning the guard's break into a return: both raise)."""
    def f(p):
        return 0.001 + np.exp(-0.5 * ((((p - 0.3) + 0.5) % 1) - 0.5) ** 2 / WIDTH_CYCLES**2)
    tpl = _DerivativeDisagrees(f(np.arange(4096) / 4096))
    est = ToaEstimator(tpl, max_events=1000)
    rng = np.random.default_rng(seed)
    ph = (0.3 + rng.normal(0.0, WIDTH_CYCLES, n_photons)) % 1.0
    res = est.estimate_phases(ph)
    assert res.status == ToaStatus.OK, res.reason
    assert -0.5 <= res.theta_cycles < 0.5 and 0.0 < res.pulsed_fraction <= est._alpha_max
    # the pulse is at 0.3 in the template and in the data: theta 0 within 5 sigma (width/sqrt n)
    assert abs(res.theta_cycles) < 5.0 * WIDTH_CYCLES / np.sqrt(n_photons)
    got = _loglike(tpl, ph, res.theta_cycles, res.pulsed_fraction)
    assert abs(got - res.log_likelihood_ratio) < 1e-9
