"""Two diagnostic functions no other fast test runs, each against an independent computation.

- `PhasePredictor.phase_cycles` (the per-segment phase series evaluated as float cycles from each
  segment's start): for a model of constant spin frequency F, phase(t) = F (t - T), and an SSB
  delay linear in the offset, d(x) = a + b x, the series is exact (degree >= 1) and
  phase_cycles(x) = frac(phase at the segment's start) + F ((x - e_s) + (d(x) - d(e_s))),
  e_s the segment's start, with F = 29.6 Hz written here, not read from the code.
- `NavEKF.innovation_sigma`: sqrt(h P h') by numpy on the same matrix, and 0 when h P h' is not
  positive (a zero row, or a P with that direction's variance 0).
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.timescales import MissionTime
from flightnav.ekf import NavEKF
from flightnav.phase_prediction import PhasePredictor
from flightnav.status import ToaStatus

F_HZ = 29.6
T_MODEL = MissionTime(852_000_000, 0.25)
T_REF = MissionTime(852_000_123, 0.5)
A_S, B = 0.0123, 2.5e-5


class ConstantSpin:
    """phase(t) = F (t - T_MODEL): (whole cycles, fraction in [0, 1))."""

    def phase(self, t):
        n, f = t.diff_parts(T_MODEL)
        ph = F_HZ * n.astype(np.float64) + F_HZ * f
        cyc = np.floor(ph)
        return cyc.astype(np.int64), ph - cyc

    def frequency_hz(self, t):
        return np.full(np.shape(t.sec), F_HZ)


class LinearDelay:
    def evaluate(self, x):
        return A_S + B * np.asarray(x, dtype=np.float64)


def _model_phase(x):
    """F (t_ssb - T_MODEL) at offset x, t_ssb = T_REF + x + d(x)."""
    return F_HZ * ((T_REF - T_MODEL) + x + A_S + B * x)


def test_phase_cycles_follow_the_model_phase_from_each_segment_start():
    span = 5000.0
    pp = PhasePredictor(ConstantSpin(), LinearDelay(), T_REF, span, segment_s=1500.0, degree=4)
    assert pp.status == ToaStatus.OK and pp.n_segments == 4
    assert pp.seg_len_s == span / 4 and pp.max_fit_error_cycles < 1e-9
    x = np.array([0.0, 1.0, 1249.0, 1250.0, 2000.5, 3749.99, 3750.0, 4999.0, 5000.0])
    got = pp.phase_cycles(x)
    seg = np.minimum((x // 1250.0).astype(int), 3)
    start = seg * 1250.0
    ph0 = _model_phase(start)
    want = (ph0 - np.floor(ph0)) + F_HZ * ((x - start) * (1.0 + B))
    assert np.max(np.abs(got - want)) < 2e-9
    # beyond the span on either side: the first and the last segment's series, extrapolated
    out = pp.phase_cycles(np.array([-20.0, span + 30.0]))
    ph_first, ph_last = _model_phase(0.0), _model_phase(3750.0)
    assert abs(out[0] - ((ph_first - np.floor(ph_first)) - F_HZ * 20.0 * (1 + B))) < 2e-9
    assert abs(out[1] - ((ph_last - np.floor(ph_last)) + F_HZ * 1280.0 * (1 + B))) < 2e-9
    # the flight fold is the same phase modulo 1
    xs = np.sort(np.random.default_rng(1).uniform(0.0, span, 200))
    folded = pp.fold(xs, np.empty_like(xs))
    d = (pp.phase_cycles(xs) - folded) % 1.0
    assert np.all(np.minimum(d, 1.0 - d) < 1e-8)
    assert pp.frequency_ssb_hz == F_HZ and abs(pp.delay_rate - B) < 1e-12


def test_innovation_sigma_is_the_predicted_spread_of_one_row():
    ekf = NavEKF(4, lambda x, t, dt: (0, x, np.eye(4)), lambda dt: np.zeros((4, 4)))
    rng = np.random.default_rng(4)
    a = rng.standard_normal((4, 4))
    P = a @ a.T + 0.5 * np.eye(4)
    assert ekf.initialise(np.zeros(4), P) == 0
    for _ in range(5):
        h = rng.standard_normal(4) * 10.0 ** rng.integers(-3, 4)
        want = math.sqrt(float(h @ ekf.P @ h))
        assert abs(ekf.innovation_sigma(h) - want) <= 1e-13 * want
    assert ekf.innovation_sigma(np.zeros(4)) == 0.0
    # a direction with no variance: h P h' is 0 (or rounds below it), the spread 0, never NaN
    P0 = np.diag([4.0, 0.0, 9.0, 1.0])
    ekf.P[:] = P0
    assert ekf.innovation_sigma(np.array([0.0, 3.0, 0.0, 0.0])) == 0.0
    assert ekf.innovation_sigma(np.array([1.0, 0.0, 0.0, 0.0])) == 2.0
    ekf.P[:] = -P0                                    # not a covariance: no square root of < 0
    assert ekf.innovation_sigma(np.array([0.0, 0.0, 1.0, 0.0])) == 0.0


class _Model(ConstantSpin):
    def __init__(self, frac=None, freq=F_HZ, boom=None):
        self._frac, self._freq, self._boom = frac, freq, boom

    def phase(self, t):
        if self._boom is not None:
            raise self._boom
        cyc, frac = super().phase(t)
        if self._frac is not None:
            frac = np.where(np.arange(frac.size) == 3, self._frac, frac)
        return cyc, frac

    def frequency_hz(self, t):
        return np.full(np.shape(t.sec), self._freq)


def test_a_model_the_predictor_cannot_use_is_bad_model_with_its_reason():
    """flightnav/phase_prediction.py: what an uploaded model cannot provide (a non-finite
    phase, a frequency not positive and finite, an exception of MODEL_ERRORS) is
    ToaStatus.BAD_MODEL with a reason, never an exception."""
    def build(model):
        return PhasePredictor(model, LinearDelay(), T_REF, 3000.0, segment_s=1500.0, degree=4)

    good = build(_Model())
    assert good.status == ToaStatus.OK and good.reason == ""
    for model, reason in ((_Model(frac=np.nan), "non-finite phase"),
                          (_Model(frac=np.inf), "non-finite phase"),
                          (_Model(freq=0.0), "non-positive or non-finite spin frequency"),
                          (_Model(freq=-F_HZ), "non-positive or non-finite spin frequency"),
                          (_Model(freq=np.nan), "non-positive or non-finite spin frequency"),
                          (_Model(boom=ValueError("epoch outside the table")),
                           "ValueError: epoch outside the table"),
                          (_Model(boom=ZeroDivisionError("x")), "ZeroDivisionError: x"),
                          (object(), "AttributeError")):
        pp = build(model)
        assert pp.status == ToaStatus.BAD_MODEL, reason
        assert pp.reason.startswith("timing model evaluation failed: ") and reason in pp.reason
