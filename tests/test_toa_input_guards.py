"""ToaEstimator's and PulseTemplate's input guards, each bad input alone, and the capacity bound.

Reference: the docstrings: `estimate_phases` takes a 1-D array of event phases (EMPTY when there
are none, TOO_MANY_EVENTS beyond `max_events`, NONFINITE for a non-finite phase);
`estimate_histogram` takes counts "in n_fine_bins equal phase bins" (shape, finite, >= 0, else
NONFINITE; EMPTY with no events); PulseTemplate needs ">= 8 finite samples with a positive mean"
(its ValueError message). A noise-free pulse, all events at phase 0.25 + spread, is accepted and
its offset found within its sigma.
"""

import math

import numpy as np
import pytest

from flightnav.status import ToaStatus
from flightnav.toa import PulseTemplate, ToaEstimator


def _template():
    def f(ph):
        d = (ph + 0.5) % 1.0 - 0.5
        return 0.05 + np.exp(-0.5 * (d / 0.02) ** 2)
    return PulseTemplate.from_function(f)


@pytest.fixture(scope="module")
def est():
    return ToaEstimator(_template(), max_events=200)


def _pulse(n, theta=0.25, seed=1):
    rng = np.random.default_rng(seed)
    return (theta + 0.02 * rng.standard_normal(n)) % 1.0


@pytest.mark.parametrize("phases, status", [
    (np.zeros((10, 2)), ToaStatus.EMPTY), (np.array([]), ToaStatus.EMPTY),
    (np.zeros(201), ToaStatus.TOO_MANY_EVENTS),
    (np.r_[_pulse(50), np.inf], ToaStatus.NONFINITE),
    (np.r_[-np.inf, _pulse(50)], ToaStatus.NONFINITE),
])
def test_each_bad_phase_input_alone(est, phases, status):
    r = est.estimate_phases(phases)
    assert r.status == status and not r.ok


def test_exactly_max_events_is_accepted_and_the_offset_found(est):
    r = est.estimate_phases(_pulse(200))
    assert r.status == ToaStatus.OK
    assert abs(r.theta_cycles - 0.25) < 5 * r.sigma_theta_cycles


@pytest.mark.parametrize("case", ["short", "long", "2d", "nan", "inf", "negative"])
def test_each_bad_histogram_alone_is_nonfinite(est, case):
    c = np.histogram(_pulse(200), bins=est.n_fine_bins, range=(0, 1))[0].astype(float)
    if case == "short":
        c = c[:-1]
    elif case == "long":
        c = np.r_[c, 0.0]
    elif case == "2d":
        c = c.reshape(2, -1)
    elif case == "nan":
        c[5] = np.nan
    elif case == "inf":
        c[7] = np.inf
    else:
        c[9] = -1.0
    assert est.estimate_histogram(c).status == ToaStatus.NONFINITE


def test_good_histogram_is_accepted_and_an_empty_one_is_empty(est):
    c = np.histogram(_pulse(200), bins=est.n_fine_bins, range=(0, 1))[0]
    r = est.estimate_histogram(c)
    assert r.status == ToaStatus.OK and abs(r.theta_cycles - 0.25) < 5 * r.sigma_theta_cycles
    assert est.estimate_histogram(np.zeros(est.n_fine_bins)).status == ToaStatus.EMPTY


@pytest.mark.parametrize("samples", [np.ones(7), np.ones((8, 2)), np.r_[np.ones(8), np.nan],
                                     np.r_[np.ones(8), np.inf], np.zeros(8),
                                     -np.ones(8), np.r_[np.ones(8), -9.0]])
def test_pulse_template_refuses_each_bad_sample_set(samples):
    with pytest.raises(ValueError, match=">= 8 finite samples with a positive mean"):
        PulseTemplate(samples)


def test_pulse_template_accepts_eight_samples_normalised_to_mean_one():
    # reference: the docstring (any positive scale, normalised to mean 1): a constant profile
    # of any level is the constant 1
    t = PulseTemplate(np.full(8, 3.0), n_table=64)
    np.testing.assert_allclose(t.evaluate(np.linspace(0, 1, 5)), 1.0, rtol=1e-12)
