"""Fake instrument (sim.truth.instrument), onboard clock and LinearTrajectory (sim.truth.kinematics)."""

import math

import numpy as np
import pytest

from ephemeris.constants import AU_M, C_MPS, L_B
from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import utc_to_mission
from sim.truth.instrument import (EVENT_DTYPE, CollimatedInstrument, FocusingInstrument, TrueClock,
                            generate_dwell, true_ssb_delay_s)
from sim.truth.kinematics import LinearTrajectory, Trajectory


@pytest.fixture(scope="module")
def setup():
    t_start = utc_to_mission("2027-06-01T00:00:00")
    t0s = float(t_start.to_seconds())
    traj = LinearTrajectory([0.3 * AU_M, 1.2 * AU_M, 0.0], [-2.0e4, 3.0e3, 0.0], t0s,
                            t0s + 30_000.0)
    return t_start, traj


def test_backgrounds_follow_the_documented_model():
    f = FocusingInstrument()
    c = CollimatedInstrument()
    # CXB inside a 3.6 arcmin-radius circle (0.0113 deg^2) plus a smaller detector share
    assert f.region_deg2 == pytest.approx(math.pi * (3.6 / 60) ** 2)
    sky = 2.7e-3 * f.region_deg2
    assert sky < f.background_ph_cm2_s() < 2 * sky
    # a PSF 3x wider (MIXS-T) has 9x the sky background (paper section 5)
    wide = FocusingInstrument(psf_fwhm_arcmin=3 * 3.6)
    assert wide.background_ph_cm2_s() == pytest.approx(9 * f.background_ph_cm2_s(), rel=1e-12)
    assert c.background_ph_cm2_s() > 2.7e-3
    assert c.background_ph_cm2_s() > 100 * f.background_ph_cm2_s()


def test_dwell_counts_order_and_record_type(setup):
    t_start, traj = setup
    psr = get_pulsar("B1821-24")
    clock = TrueClock(np.random.default_rng(1), 40_000.0)
    flux = 5e-3
    n_src, n_bkg = [], []
    for seed in range(20):
        dw = generate_dwell(np.random.default_rng(seed), FocusingInstrument(), psr,
                            psr.timing_model, traj, t_start, 10_000.0, t_start, clock, flux,
                            psr.pulsed_fraction)
        ev = dw.events
        assert ev.dtype == EVENT_DTYPE
        assert np.all(np.diff(ev["clock_ns"]) >= 0)
        assert np.all(ev["clock_ns"] % 100 == 0)                 # 100 ns time resolution
        assert dw.start_clock_ns <= ev["clock_ns"][0] and ev["clock_ns"][-1] <= dw.end_clock_ns
        assert np.all((ev["energy_kev"] >= 2.0) & (ev["energy_kev"] <= 10.0))
        n_src.append(dw.n_source)
        n_bkg.append(dw.n_background)
    inst = FocusingInstrument()
    exp_src = flux * psr.pulsed_fraction * 50.0 * 1e4
    exp_bkg = (inst.background_ph_cm2_s() + flux * (1 - psr.pulsed_fraction)) * 50.0 * 1e4
    assert np.mean(n_src) == pytest.approx(exp_src, abs=4 * math.sqrt(exp_src / 20))
    assert np.mean(n_bkg) == pytest.approx(exp_bkg, abs=4 * math.sqrt(exp_bkg / 20) + 1)
    assert np.var(n_src) == pytest.approx(exp_src, rel=0.8)     # Poisson


def test_source_photons_arrive_at_the_true_phase(setup):
    """Invert the chain independently: clock -> tau -> TDB -> exact delay -> model phase; the
    source photons' phases must follow the template (mean phase of the main peak ~ 0)."""
    t_start, traj = setup
    psr = get_pulsar("B0531+21")
    bias = 3.7e-6
    clock = TrueClock(np.random.default_rng(2), 40_000.0, bias0_s=bias, drift0=1e-12)
    dw = generate_dwell(np.random.default_rng(3), FocusingInstrument(), psr, psr.timing_model,
                        traj, t_start, 3000.0, t_start, clock, 0.5, 1.0)
    src = dw.events["clock_ns"][dw.is_source]
    tau = src * 1e-9                                       # tau - tau0, b ~ constant here
    tau = tau - clock.bias_s(tau)
    t0s = float(t_start.to_seconds())
    # TDB offset: x - D(x) = tau  ->  fixed point on D from the trajectory
    x = tau.copy()
    for _ in range(3):
        x = tau + traj.tdb_minus_tau_s(t0s + x)
    from ephemeris.planets import default_de421
    r = traj.state(t0s + x)[0]
    rs = default_de421().posvel("sun", t0s + x)[0]
    # the truth moves the direction by the proper motion from POSEPOCH (checked against astropy
    # in tests/test_proper_motion.py)
    n_t = psr.direction_icrf(t0s + x)
    t_ssb = t_start + (x + true_ssb_delay_s(r, rs, n_t, psr.distance_m))
    _, frac = psr.timing_model.phase(t_ssb)
    prof_peak = psr.profile.peak_phase
    d = (frac - prof_peak + 0.5) % 1.0 - 0.5
    core = d[np.abs(d) < 0.02]
    # the main peak's photons centre on the template's peak to < 1 us (Crab: 3e-5 cycles)
    assert abs(np.mean(core)) < 3e-5 + 4 * np.std(core) / math.sqrt(core.size)
    # and the phase histogram follows the template (chi-square over 64 bins)
    h, _ = np.histogram(frac % 1.0, bins=64, range=(0, 1))
    expect = psr.profile.sample(64) / 64 * frac.size
    chi2 = np.sum((h - expect) ** 2 / np.maximum(expect, 1))
    assert chi2 < 64 + 5 * math.sqrt(2 * 64)


def test_dead_time_removes_close_pairs(setup):
    t_start, traj = setup
    psr = get_pulsar("B0531+21")
    clock = TrueClock(np.random.default_rng(1), 40_000.0)
    inst = FocusingInstrument(dead_time_ns=200_000)          # exaggerated: 0.2 ms
    dw = generate_dwell(np.random.default_rng(4), inst, psr, psr.timing_model, traj, t_start,
                        500.0, t_start, clock, 1.54, psr.pulsed_fraction)
    assert dw.n_dead > 0
    assert np.min(np.diff(dw.events["clock_ns"])) >= 200_000


def test_clock_noise_follows_allan_coefficients():
    """Bias variance after tau: q1 tau + q2 tau^3 / 3 (docs/physics.md section 7)."""
    h0, hm2 = 2e-24, 1e-33
    tau = 86_400.0
    b = []
    for seed in range(300):
        c = TrueClock(np.random.default_rng(seed), tau, h0=h0, h_minus2=hm2, step_s=3600.0)
        b.append(float(c.bias_s(tau)))
    q1, q2 = h0 / 2, 2 * math.pi ** 2 * hm2
    expect = q1 * tau + q2 * tau ** 3 / 3
    assert np.var(b) == pytest.approx(expect, rel=0.25)


def test_linear_trajectory_proper_time_rate():
    """At rest 1 AU from the Sun: d(TDB - tau)/dTDB = U/c^2 - L_B ~ -5.6e-9 (docs/physics.md 2)."""
    t0 = float(utc_to_mission("2027-01-01T00:00:00").to_seconds())
    traj = LinearTrajectory([0.0, AU_M, 0.0], [0.0, 0.0, 0.0], t0, t0 + 86_400.0)
    assert isinstance(traj, Trajectory)
    d = traj.tdb_minus_tau_s(np.array([t0, t0 + 86_400.0]))
    assert d[0] == 0.0
    rate = d[1] / 86_400.0
    assert -7e-9 < rate < -4e-9
    sun_only = 1.32712440018e20 / AU_M / C_MPS ** 2 - L_B
    assert rate == pytest.approx(sun_only, abs=3e-10)
    moving = LinearTrajectory([0.0, AU_M, 0.0], [3e4, 0.0, 0.0], t0, t0 + 86_400.0, bodies=())
    assert moving.tdb_minus_tau_s(np.array([t0 + 86_400.0]))[0] / 86_400.0 == pytest.approx(
        0.5 * 9e8 / C_MPS ** 2 - L_B, rel=1e-9)


@pytest.mark.parametrize("name,flux,dead_ns,dur_s,seg_s", [
    ("B1821-24", 5e-3, 0, 10_000.0, 1000.0),            # few photons, many empty segments
    ("B0531+21", 1.54, 0, 5_000.0, 1000.0),             # the Crab: ~1e4 photons per segment
    ("B0531+21", 1.54, 200_000, 3_000.0, 250.0),        # heavy dead time across segment edges
    ("B1937+21", 4e-5, 1_000, 20_000.0, 1000.0)])       # mostly background
def test_batched_segments_give_the_per_segment_loops_events(setup, name, flux, dead_ns, dur_s,
                                                            seg_s):
    """The batched photon generator against the previous segment-by-segment loop
    (generate_dwell(per_segment=True)), same seed: every event, flag and count bit-identical.
    (A refactoring check, not a physics one: the physics checks are the tests above.)"""
    t_start, traj = setup
    psr = get_pulsar(name)
    inst = FocusingInstrument(dead_time_ns=dead_ns)
    out = []
    for per_segment in (False, True):
        clock = TrueClock(np.random.default_rng(1), 40_000.0)
        out.append(generate_dwell(np.random.default_rng(7), inst, psr, psr.timing_model, traj,
                                  t_start, dur_s, t_start, clock, flux, psr.pulsed_fraction,
                                  segment_s=seg_s, per_segment=per_segment))
    new, old = out
    assert new.events.size > 0
    assert new.events.tobytes() == old.events.tobytes()
    assert new.is_source.tobytes() == old.is_source.tobytes()
    assert new.extra["x_tdb_s"].tobytes() == old.extra["x_tdb_s"].tobytes()
    assert (new.n_source, new.n_background, new.n_dead) == (old.n_source, old.n_background,
                                                           old.n_dead)
    if dead_ns >= 200_000:
        assert new.n_dead > 0


@pytest.mark.parametrize("unsorted", [False, True])
def test_merge_ranks_are_the_per_segment_searches(unsorted):
    """`_merge` places each background photon after the source photons of its segment at or
    before it: one search over the dwell when the source times are sorted across segments,
    else one per segment; both against the per-segment searches written out."""
    from types import SimpleNamespace

    from sim.truth.photon_segments import _merge

    rng = np.random.default_rng(21)
    g = SimpleNamespace(n_seg=6, seg=10.0)
    counts_s = np.array([3, 0, 5, 1, 0, 4])
    seg_s = np.repeat(np.arange(6), counts_s)
    xs = np.sort(seg_s * 10.0 + rng.uniform(-0.5, 10.5, seg_s.size))    # spills over the edges
    if unsorted:
        xs[[3, 4]] = xs[[4, 3]]
    counts_b = np.array([2, 3, 0, 4, 1, 2])
    bkg_u = rng.random(counts_b.sum())
    xm, flag, seg_m = _merge(g, seg_s, xs.copy(), bkg_u, counts_b)
    start_s = np.concatenate([[0], np.cumsum(counts_s)])
    expect = []
    for s in range(6):
        xss = xs[start_s[s]:start_s[s + 1]]
        xb = np.sort(s * 10.0 + 10.0 * bkg_u[counts_b[:s].sum():counts_b[:s + 1].sum()])
        pos = np.searchsorted(xss, xb, side="right") + np.arange(xb.size)
        part = np.empty(xss.size + xb.size)
        is_src = np.ones(part.size, dtype=bool)
        is_src[pos] = False
        part[pos], part[is_src] = xb, xss
        expect.append((part, is_src))
    assert xm.tobytes() == np.concatenate([p for p, _ in expect]).tobytes()
    assert flag.tobytes() == np.concatenate([f for _, f in expect]).tobytes()
