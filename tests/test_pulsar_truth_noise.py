"""Pulsar truth (sim.truth.pulsars): red noise level, glitches, ground-station uploads."""

import math

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.pulsars import get_pulsar, timing_model_error_s
from ephemeris.timescales import MissionTime, utc_to_mission
from sim.truth.pulsars import PulsarTruth

T0 = float(utc_to_mission("2027-01-01T00:00:00").to_seconds())


def _prediction_error_s(truth, model, t):
    """Arrival-time error of `model` against the truth at SSB epoch t (s)."""
    tm = MissionTime.from_seconds(t)
    _, f1 = truth.phase(tm)
    _, f2 = model.phase(tm)          # integer counts differ after a re-base: compare fractions
    d = f2 - f1
    d = d - np.round(d)
    return float(d) / truth.f0_hz


@pytest.mark.parametrize("name,age", [("B1937+21", 90 * DAY_S), ("B0531+21", 3 * DAY_S)])
def test_upload_error_grows_at_the_catalogued_level(name, age):
    """Upload at the fit epoch matches the truth; after `age` the rms error is the shared
    timing_model_error_s figure (chi-square tolerance for 60 realisations)."""
    psr = get_pulsar(name)
    errs0, errs = [], []
    for seed in range(60):
        rng = np.random.default_rng(seed)
        truth = PulsarTruth(psr, rng, T0, T0 + 200 * DAY_S, glitches=False)
        fit = MissionTime.from_seconds(T0 + 50 * DAY_S)
        model = truth.ground_model(fit)
        errs0.append(_prediction_error_s(truth, model, T0 + 50 * DAY_S))
        errs.append(_prediction_error_s(truth, model, T0 + 50 * DAY_S + age))
    assert np.max(np.abs(errs0)) < 1e-10
    rms = math.sqrt(np.mean(np.square(errs)))
    expect = float(timing_model_error_s(psr, age))
    assert 0.65 * expect < rms < 1.4 * expect


def test_fit_error_is_realistic_and_seeded():
    psr = get_pulsar("J0437-4715")
    truth = PulsarTruth(psr, np.random.default_rng(1), T0, T0 + 10 * DAY_S)
    fit = MissionTime.from_seconds(T0 + DAY_S)
    m1 = truth.ground_model(fit, np.random.default_rng(5))
    m2 = truth.ground_model(fit, np.random.default_rng(5))
    e1 = _prediction_error_s(truth, m1, T0 + DAY_S)
    assert e1 == _prediction_error_s(truth, m2, T0 + DAY_S)
    assert 1e-10 < abs(e1) < 1e-6
    again = PulsarTruth(psr, np.random.default_rng(1), T0, T0 + 10 * DAY_S)
    t = np.linspace(T0, T0 + 10 * DAY_S, 7)
    assert np.array_equal(truth.timing_noise_s(t), again.timing_noise_s(t))


def test_glitch_adds_a_growing_phase_and_crab_rate():
    psr = get_pulsar("B0531+21")
    size = 1e-8
    tg = T0 + 2 * DAY_S
    truth = PulsarTruth(psr, np.random.default_rng(0), T0, T0 + 10 * DAY_S, noise_scale=0.0,
                        glitches=[(tg, size)])
    model = truth.ground_model(MissionTime.from_seconds(T0 + DAY_S))
    # 1e-8 glitch: 0.86 ms per day (docs/physics.md section 11)
    err = _prediction_error_s(truth, model, tg + DAY_S) - _prediction_error_s(truth, model, tg)
    assert abs(err) == pytest.approx(size * DAY_S, rel=0.2)  # modulo a pulse period
    n = [len(PulsarTruth(psr, np.random.default_rng(s), T0, T0 + 4 * 365.25 * DAY_S,
                         noise_scale=0.0).glitches) for s in range(200)]
    assert np.mean(n) == pytest.approx(2.0, abs=0.35)        # 0.5 per year
    msp = PulsarTruth(get_pulsar("B1937+21"), np.random.default_rng(0), T0, T0 + 3e8)
    assert msp.glitches == []
