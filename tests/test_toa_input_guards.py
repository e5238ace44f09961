"""ToaEstimator's and PulseTemplate's input guards, each bad input alone, and the capacity bound.

Reference: the docstrings: `estimate_phases` takes a 1-D array of event phases (EMPTY when there
are none, TOO_MANY_EVENTS beyond `max_events`, NONFINITE for a non-finite phase);
`estimate_histogram` takes counts "in n_fine_bins equal phase bins" (shape, finite, >= 0, else
NONFINITE; EMPTY with no events); PulseTemplate needs ">= 8 finite samples with a positive mean"
(its ValueError message). A noise-free pulse, all events at phase 0.25 + spread, is accepted and
its offset found within its sigma.
"""

import types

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


# -- estimate_dwell's clock-reading checks --------------------------------------------------------
# Reference: estimate_dwell's statuses (EMPTY, TOO_MANY_EVENTS, NONFINITE for non-finite or
# non-numeric readings, OUT_OF_ORDER when a reading is earlier than the one before, OUTSIDE_DWELL
# when the first is before the dwell's start or the last after its end, the context's own
# status passed through). The context is a stand-in with the fields the chain reads; its
# predictor folds each event to a pulse at phase 0.25 (as a timing model would), so the readings
# that pass every check give a detection (status OK), which shows the checks let them through.

START, END = 1_000, 1_000 + 10 ** 9


class _Predictor:
    frequency_ssb_hz = 29.6
    delay_rate = 0.0

    def fold(self, x, out):
        out[:] = _pulse(x.shape[0], seed=2)


def _ctx(status=ToaStatus.OK):
    return types.SimpleNamespace(status=status, reason="stand-in", start_clock_ns=START,
                                 end_clock_ns=END, clock_drift=0.0, rate_poly=np.zeros(1),
                                 predictor=_Predictor(), t_ref=0.0,
                                 partials_s_per_m=np.zeros(3))


def _clock(n=150):
    return np.linspace(START, END, n).astype(np.int64)


@pytest.mark.parametrize("case, status", [
    ("2d", ToaStatus.EMPTY), ("empty", ToaStatus.EMPTY), ("too_many", ToaStatus.TOO_MANY_EVENTS),
    ("float_nan", ToaStatus.NONFINITE), ("complex", ToaStatus.NONFINITE),
    ("text", ToaStatus.NONFINITE), ("swapped", ToaStatus.OUT_OF_ORDER),
    ("first_before_start", ToaStatus.OUTSIDE_DWELL), ("last_after_end", ToaStatus.OUTSIDE_DWELL),
    ("ctx_bad", ToaStatus.BAD_MODEL)])
def test_each_bad_clock_input_alone_has_its_status(est, case, status):
    c, ctx = _clock(), _ctx()
    if case == "2d":
        c = c.reshape(2, -1)
    elif case == "empty":
        c = c[:0]
    elif case == "too_many":
        c = np.linspace(START, END, 201).astype(np.int64)
    elif case == "float_nan":
        c = c.astype(float)
        c[3] = np.nan
    elif case == "complex":
        c = c.astype(complex)
    elif case == "text":
        c = c.astype(str)
    elif case == "swapped":
        c[[70, 71]] = c[[71, 70]]
    elif case == "first_before_start":
        c[0] = START - 1
    elif case == "last_after_end":
        c[-1] = END + 1
    else:
        ctx = _ctx(ToaStatus.BAD_MODEL)
    r = est.estimate_dwell(c, ctx)
    assert r.status == status and not r.ok and r.reason


@pytest.mark.parametrize("case", ["ints", "floats", "equal_neighbours", "exactly_200"])
def test_readings_that_pass_every_check_are_estimated(est, case):
    c = _clock()
    if case == "floats":
        c = c.astype(float)
    elif case == "equal_neighbours":
        c[71] = c[70]                           # simultaneous events are not out of order
    elif case == "exactly_200":
        c = _clock(200)
    r = est.estimate_dwell(c, _ctx())
    assert r.status == ToaStatus.OK, r.reason
    assert r.dt_s == pytest.approx(r.theta_cycles / 29.6) and abs(r.theta_cycles - 0.25) < 0.05
