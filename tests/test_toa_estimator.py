"""TOA estimation (flightnav.toa): ML offset, Fisher sigma, detection, bad input, phase
prediction, and the delta-correction measurement's sign and Jacobian."""

import math

import numpy as np
import pytest

from ephemeris.constants import AU_M, C_MPS
from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import MissionTime, utc_to_mission
from flightnav.status import ToaStatus
from flightnav.toa import DwellContext, PulseTemplate, ToaEstimator


def gauss_template(width=0.02):
    def f(ph):
        d = (ph + 0.5) % 1.0 - 0.5
        return 0.05 + np.exp(-0.5 * (d / width) ** 2)
    return PulseTemplate.from_function(f)


def draw_phases(rng, tpl, n_src, n_bkg, theta):
    grid = np.arange(tpl.n_table) / tpl.n_table
    cdf = np.cumsum(tpl.evaluate(grid + 0.5 / tpl.n_table))
    cdf /= cdf[-1]
    src = (np.searchsorted(cdf, rng.random(n_src)) + rng.random(n_src)) / tpl.n_table
    ph = np.concatenate([src + theta, rng.random(n_bkg)])
    rng.shuffle(ph)
    return ph


@pytest.mark.parametrize("theta", [0.0, 0.2371, -0.4995, 0.4999])
def test_ml_recovers_offset_within_fisher_sigma(theta):
    rng = np.random.default_rng(1)
    tpl = gauss_template()
    est = ToaEstimator(tpl, max_events=100_000)
    res = est.estimate_phases(draw_phases(rng, tpl, 3000, 20000, theta))
    assert res.status == ToaStatus.OK, res.reason
    d = (res.theta_cycles - theta + 0.5) % 1.0 - 0.5
    assert abs(d) < 4 * res.sigma_theta_cycles
    assert -0.5 <= res.theta_cycles < 0.5
    assert res.source_counts == pytest.approx(3000 * 1.0, rel=0.1)


def test_fisher_sigma_is_the_observed_spread():
    """ML variance over 300 trials within chi-square bounds of the Fisher variance."""
    rng = np.random.default_rng(2)
    tpl = gauss_template(0.03)
    est = ToaEstimator(tpl, max_events=5000)
    errs, sig = [], []
    for _ in range(300):
        th = rng.uniform(-0.5, 0.5)
        res = est.estimate_phases(draw_phases(rng, tpl, 300, 800, th))
        if res.ok:
            errs.append((res.theta_cycles - th + 0.5) % 1.0 - 0.5)
            sig.append(res.sigma_theta_cycles)
    errs = np.array(errs)
    assert len(errs) > 290
    ratio = np.mean(errs ** 2) / np.mean(np.array(sig) ** 2)
    assert 0.8 < ratio < 1.25
    assert abs(np.mean(errs)) < 3 * np.std(errs) / math.sqrt(len(errs))


def test_binned_path_equals_unbinned_for_many_events():
    rng = np.random.default_rng(3)
    tpl = gauss_template(0.01)
    ph = draw_phases(rng, tpl, 20000, 60000, 0.123)
    est = ToaEstimator(tpl, max_events=100_000, unbinned_max=10 ** 6)
    exact = est.estimate_phases(ph)
    binned = ToaEstimator(tpl, max_events=100_000, unbinned_max=1000).estimate_phases(ph)
    assert exact.ok and binned.ok
    assert abs(exact.theta_cycles - binned.theta_cycles) < 0.05 * exact.sigma_theta_cycles
    assert binned.sigma_theta_cycles == pytest.approx(exact.sigma_theta_cycles, rel=1e-3)


def test_no_pulse_is_refused_with_a_reason():
    rng = np.random.default_rng(4)
    est = ToaEstimator(gauss_template(), max_events=10_000)
    res = est.estimate_phases(rng.random(5000))
    assert res.status == ToaStatus.NOT_DETECTED
    assert "H =" in res.reason and not res.ok


def test_low_snr_is_refused():
    """A broad template with a marginal detection: sigma beyond the Gaussian regime."""
    rng = np.random.default_rng(5)
    est = ToaEstimator(gauss_template(0.15), max_events=10_000, max_false_alarm=0.5,
                       max_sigma_cycles=0.01)
    res = est.estimate_phases(draw_phases(rng, gauss_template(0.15), 60, 400, 0.1))
    assert res.status in (ToaStatus.LOW_SNR, ToaStatus.NOT_DETECTED)
    assert res.reason


def test_bad_phase_input_statuses():
    est = ToaEstimator(gauss_template(), max_events=100)
    assert est.estimate_phases(np.array([])).status == ToaStatus.EMPTY
    assert est.estimate_phases(np.array([0.1, np.nan])).status == ToaStatus.NONFINITE
    assert est.estimate_phases(np.zeros(101)).status == ToaStatus.TOO_MANY_EVENTS
    assert est.estimate_histogram(np.zeros(7)).status == ToaStatus.NONFINITE
    assert est.estimate_histogram(np.zeros(16384)).status == ToaStatus.EMPTY


# ---- full dwell chain -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def crab():
    return get_pulsar("B0531+21")


@pytest.fixture(scope="module")
def static_setup(crab):
    from sim.truth.kinematics import LinearTrajectory

    t_start = utc_to_mission("2027-01-01T00:00:00")
    t0s = float(t_start.to_seconds())
    traj = LinearTrajectory([0.0, AU_M, 0.0], [0.0, 0.0, 0.0], t0s, t0s + 3000.0)
    return t_start, traj


def _context(crab, t_start, traj, r_offset=np.zeros(3), bias_est=0.0, end_ns=2_000_000_000_000):
    from ephemeris.planets import default_de421

    eph = default_de421()
    t0s = float(t_start.to_seconds())

    def positions(x):
        ts = t0s + np.asarray(x)
        return traj.state(ts)[0] + r_offset, eph.posvel("sun", ts)[0]
    rate = float(traj.rate(np.array(t0s + 1000.0)))
    # framed, as the navigator does, along the direction moved by the proper motion to mid-dwell
    # (the photon generator's truth moves it from POSEPOCH)
    n_mid = crab.direction_icrf(t0s + 1000.0)
    return DwellContext(t_start, 0, end_ns, bias_est, 0.0, 0.0, rate, positions,
                        n_mid, crab.distance_m, crab.timing_model)


def _dwell(crab, t_start, traj, seed, bias=0.0, tobs=2000.0):
    from sim.truth.instrument import FocusingInstrument, TrueClock, generate_dwell

    clock = TrueClock(np.random.default_rng(0), 4000.0, bias0_s=bias)
    return generate_dwell(np.random.default_rng(seed), FocusingInstrument(), crab,
                          crab.timing_model, traj, t_start, tobs, t_start, clock,
                          crab.flux_ph_cm2_s, crab.pulsed_fraction)


def test_phase_predictor_matches_exact_model_to_picoseconds(crab, static_setup):
    """The per-segment series against the exact MissionTime evaluation (binary pulsars too)."""
    from flightnav.barycentre import ssb_delay_s

    t_start, traj = static_setup
    for name in ("J1012+5307", "J0437-4715", "B1937+21"):
        psr = get_pulsar(name)
        ctx = DwellContext(t_start, 0, 60_000 * 10 ** 9, 0.0, 0.0, 0.0, 0.0,
                           lambda x: (np.tile([0.0, AU_M, 0.0], (len(x), 1)),
                                      np.tile([1e9, 0.0, 0.0], (len(x), 1))),
                           psr.unit_vector_icrf, psr.distance_m, psr.timing_model)
        assert ctx.status == 0, ctx.reason
        x = np.sort(np.random.default_rng(1).random(400)) * 59_999.0
        got = ctx.predictor.fold(x, np.empty(400))
        r = np.tile([0.0, AU_M, 0.0], (400, 1))
        rs = np.tile([1e9, 0.0, 0.0], (400, 1))
        t_ssb = t_start + (x + ssb_delay_s(r, rs, psr.unit_vector_icrf, 1 / psr.distance_m))
        _, frac = psr.timing_model.phase(t_ssb)
        d = (got - frac + 0.5) % 1.0 - 0.5
        assert np.max(np.abs(d)) / psr.f0_hz < 1e-11, name   # 10 ps
        assert ctx.predictor.max_fit_error_cycles / psr.f0_hz < 1e-11


def test_dwell_measurement_sign_and_jacobian(crab, static_setup):
    """z = c dt = H [r_true - r_est; b_true - b_est] + noise."""
    t_start, traj = static_setup
    dw = _dwell(crab, t_start, traj, seed=7)
    est = ToaEstimator(PulseTemplate(crab.profile.evaluate(np.arange(4096) / 4096)),
                       max_events=500_000)
    truth_ctx = _context(crab, t_start, traj)
    base = est.estimate_dwell(dw.events["clock_ns"], truth_ctx)
    assert base.ok, base.reason
    assert abs(base.z_m) < 4 * base.sigma_m
    # navigator thinks it is 30 km closer to the pulsar than it is: r_true - r_est = -30 km n
    dr = -30e3 * crab.unit_vector_icrf
    res = est.estimate_dwell(dw.events["clock_ns"], _context(crab, t_start, traj, r_offset=-dr))
    assert res.ok
    pred = float(res.h_position @ dr)
    assert pred == pytest.approx(30e3, rel=1e-3)           # H = -(n + ...): +30 km
    assert res.z_m - base.z_m == pytest.approx(pred, abs=0.02 * abs(pred))
    # clock reads 10 us ahead of the navigator's belief: z = c (1 + delay rate) 10 us
    dwb = _dwell(crab, t_start, traj, seed=7, bias=10e-6)
    res_b = est.estimate_dwell(dwb.events["clock_ns"], truth_ctx)
    assert res_b.ok
    assert res_b.h_clock_bias == pytest.approx(C_MPS, rel=2e-4)
    assert res_b.z_m == pytest.approx(res_b.h_clock_bias * 10e-6, abs=4 * res_b.sigma_m)
    assert isinstance(res.epoch, MissionTime)
    assert abs(res.epoch - (t_start + 1000.0)) < 20.0


def test_dwell_bad_inputs_give_status_never_exceptions(crab, static_setup):
    t_start, traj = static_setup
    ctx = _context(crab, t_start, traj, end_ns=2_000_000_000_000)
    est = ToaEstimator(PulseTemplate(crab.profile.evaluate(np.arange(4096) / 4096)),
                       max_events=1000)
    ok_clock = np.arange(0, 1000, dtype=np.int64) * 1_000_000
    cases = {
        ToaStatus.EMPTY: np.array([], dtype=np.int64),
        ToaStatus.OUT_OF_ORDER: ok_clock[::-1].copy(),
        ToaStatus.NONFINITE: np.array([1.0, np.inf, 3.0]),
        ToaStatus.OUTSIDE_DWELL: ok_clock + 2_000_000_000_000 - 10,
        ToaStatus.TOO_MANY_EVENTS: np.arange(1001, dtype=np.int64),
        ToaStatus.NOT_DETECTED: ok_clock,   # evenly spaced: no pulse at the Crab's period
    }
    for status, clock in cases.items():
        res = est.estimate_dwell(clock, ctx)
        assert res.status == status, (status, res.reason)
        assert res.reason and not res.ok
    # a broken timing model (uploaded garbage) is a status too
    bad = DwellContext(t_start, 0, 10 ** 12, 0.0, 0.0, 0.0, 0.0,
                       lambda x: (np.full((len(x), 3), np.nan), np.zeros((len(x), 3))),
                       crab.unit_vector_icrf, crab.distance_m, crab.timing_model)
    assert bad.status == ToaStatus.BAD_MODEL
    assert est.estimate_dwell(ok_clock, bad).status == ToaStatus.BAD_MODEL
    broken = DwellContext(t_start, 0, 10 ** 12, 0.0, 0.0, 0.0, 0.0,
                          lambda x: (np.zeros((len(x), 3)) + AU_M, np.zeros((len(x), 3))),
                          crab.unit_vector_icrf, crab.distance_m, object())
    assert broken.status == ToaStatus.BAD_MODEL and "timing model" in broken.reason


def test_template_from_profile_bin_means_has_no_phase_shift(crab):
    """PulseProfile.sample gives bin means at bin centres: from_profile must not shift the
    template by half a bin (4 us for the Crab)."""
    exact = PulseTemplate(crab.profile.evaluate(np.arange(4096) / 4096))
    binned = PulseTemplate.from_profile(crab.profile)
    naive = PulseTemplate(crab.profile.sample(4096))
    ph = np.linspace(-0.03, 0.03, 20001) + crab.profile.peak_phase

    def peak(t):          # centroid of the main peak (the tables are piecewise linear)
        f = t.evaluate(ph)
        return float(np.sum(ph * f) / np.sum(f))
    assert abs(peak(binned) - peak(exact)) < 1e-4
    assert abs(peak(naive) - peak(exact)) > 0.5 / 4096 - 1e-4


def test_overlong_dwell_is_refused(crab, static_setup):
    t_start, traj = static_setup
    ctx = _context(crab, t_start, traj, end_ns=10 ** 16)        # 1e7 s
    assert ctx.status == ToaStatus.BAD_MODEL and "exceeds" in ctx.reason


def test_full_chain_unbiased_for_a_binary_pulsar(static_setup):
    """J0437-4715 (DD binary, 3.4 lt-s orbit) at 30x its flux: events from the fake instrument
    through the flight chain; errors centred on zero with the Fisher spread. The template-
    mismatch test may refuse a dwell at its false-alarm probability 1e-3 (at most 2 of 60:
    binomial probability of more 3e-5)."""
    from sim.truth.instrument import FocusingInstrument, TrueClock, generate_dwell
    from sim.truth.xray_sources import pulsar_inputs

    t_start, traj = static_setup
    psr = get_pulsar("J0437-4715")
    clock = TrueClock(np.random.default_rng(0), 4000.0)
    ctx = _context(psr, t_start, traj)
    est = ToaEstimator(PulseTemplate.from_profile(psr.profile), max_events=50_000)
    rng = np.random.default_rng(8)
    # the template share of the photons (the broad thermal template has a floor; see pulsar_inputs)
    share = pulsar_inputs(psr, "catalogue")["pulsed_fraction"]
    z, s, mismatched = [], [], 0
    for _ in range(60):
        dw = generate_dwell(rng, FocusingInstrument(), psr, psr.timing_model, traj, t_start,
                            2000.0, t_start, clock, 30 * psr.flux_ph_cm2_s, share)
        res = est.estimate_dwell(dw.events["clock_ns"], ctx)
        if res.status == ToaStatus.TEMPLATE_MISMATCH:
            mismatched += 1
            continue
        assert res.ok, res.reason
        z.append(res.z_m)
        s.append(res.sigma_m)
    assert mismatched <= 2
    z, s = np.array(z), np.array(s)
    assert abs(np.mean(z)) < 4 * np.mean(s) / math.sqrt(z.size)
    assert 0.7 < np.std(z) / np.mean(s) < 1.4
