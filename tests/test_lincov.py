"""The linear covariance analysis (`sim.analysis.lincov*`): each test names its truth.

* no measurements: the clock block equals the two-state clock's closed form (a stated physical
  invariant), the position block the a priori mapped through finite differences of the flight
  propagator (an STM computed without the variational equations);
* one update: the closed-form Kalman update, and the delayed update equal to "update at mid and
  propagate" (Maybeck 1979, 5.11, written out with numpy);
* the consider algebra against a sample-based Monte Carlo of the same linear system (numpy
  draws, no lincov code on that side), within its statistical bound;
* the expected TOA: the Fisher sigma against the scatter of the flight estimator's fits of
  photons drawn from the profile (an independent sampler), the detection probability (the
  simulated H-test at the expected counts) against the flight estimator's own H-test decisions;
* the world equal to the filter's model: the true covariance equals the filter's;
* the reference STMs against the flight state model stepped cycle by cycle (its own path);
* the commands: one-line errors, the trade's table.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ephemeris.constants import C_MPS
from sim.analysis import lincov as L
from sim.analysis.lincov_inputs import build_inputs
from sim.analysis.lincov_products import pos_sigma_m, summary
from sim.scenario import schema


def _short(days=6.0, **changes):
    scn = schema.load_default().replace(scenario={"days": days})
    return scn.replace(**changes) if changes else scn


@pytest.fixture(scope="module")
def no_meas():
    """6 days of the default cruise with uploads off: every dwell refused (no model)."""
    scn = _short(uploads={"enabled": False})
    return L.run_lincov(build_inputs(scn))


def test_no_measurement_clock_block_is_the_two_state_closed_form(no_meas):
    res = no_meas
    assert all(d.code != 1 for d in res.dwells) and res.dwells        # refused: no model
    cfg = res.inputs.config
    q1, q2 = 0.5 * cfg.noise.clock_h0_s, 2 * math.pi ** 2 * cfg.noise.clock_h_minus2_hz
    P0 = res.inputs.P0
    t = res.t_s - res.t_s[0]
    pbb = P0[6, 6] + P0[7, 7] * t ** 2 + C_MPS ** 2 * (q1 * t + q2 * t ** 3 / 3)
    pdd = P0[7, 7] + C_MPS ** 2 * q2 * t
    np.testing.assert_allclose(res.P_filter[:, 6, 6], pbb, rtol=1e-9)
    np.testing.assert_allclose(res.P_filter[:, 7, 7], pdd, rtol=1e-9)


def test_no_measurement_position_is_p0_mapped_by_finite_difference_stm(no_meas):
    res = no_meas
    inp = res.inputs
    from flightnav.state_model import StateModel

    model = StateModel(inp.config, inp.ephemeris, 9)
    prop = model.propagator
    k = len(res.t_s) - 1
    dt = res.t_s[k] - res.t_s[0]
    x0 = np.concatenate([inp.x_ref0[:6], [1.0]])

    def end(x):
        st, xe, _, _ = prop.propagate(x, res.t_s[0], dt, with_stm=False,
                                      n_steps=prop.n_steps_for(dt))
        assert st == 0
        return xe[:6].copy()

    steps = np.array([100.0] * 3 + [1e-3] * 3 + [1e-3])
    Phi = np.zeros((6, 7))
    for j in range(7):
        d = np.zeros(7)
        d[j] = steps[j]
        Phi[:, j] = (end(x0 + d) - end(x0 - d)) / (2 * steps[j])
    P0 = np.zeros((7, 7))
    P0[:6, :6] = inp.P0[:6, :6]
    P0[6, 6] = inp.P0[8, 8]
    # process noise: the SNC closed form, through the same map (small at 6 days: checked loosely)
    P_expect = Phi @ P0 @ Phi.T
    P_got = res.P_filter[k][np.ix_([0, 1, 2, 3, 4, 5], [0, 1, 2, 3, 4, 5])]
    q = inp.config.noise.accel_psd_m2_s3
    snc_pos = q * dt ** 3 / 3
    assert np.allclose(np.diag(P_got)[:3], np.diag(P_expect)[:3], rtol=1e-4,
                       atol=3 * snc_pos)
    assert np.allclose(np.diag(P_got)[3:], np.diag(P_expect)[3:], rtol=1e-4, atol=3 * q * dt)


class _Ctx:
    def __init__(self, n):
        self.n = n
        self.eye = np.eye(n)


def _update(dw_P, phi, H, R_f, R_v, h_c, P_now, S_now):
    """`_Context._update` on (4, n, n) covariances (it works on them side by side, in place):
    the covariances and S after the update."""
    n, m = P_now.shape[1], S_now.shape[1]
    dw = L._Dwell(n, m)
    dw.X[:] = dw_P.transpose(1, 0, 2)
    dw.phi = phi
    X = np.ascontiguousarray(P_now.transpose(1, 0, 2))
    S = S_now.copy()
    L._Context._update(_Ctx(n), L.DwellRow(0, 0, 1), dw, H, R_f, R_v, h_c, X, S)
    return X.transpose(1, 0, 2), S


def _random_spd(rng, n, scale=1.0):
    a = rng.standard_normal((n, n))
    return scale * (a @ a.T + n * np.eye(n))


def test_single_update_is_the_closed_form_and_the_delayed_update_equals_update_then_propagate():
    rng = np.random.default_rng(3)
    n, m = 5, 2
    P_mid = _random_spd(rng, n)
    H = rng.standard_normal(n)
    R = 0.7
    Phi = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    Q = _random_spd(rng, n, 0.01)
    P_at_mid = np.zeros((4, n, n))
    P_at_mid[0] = P_at_mid[1 + L.PART_INITIAL] = P_mid   # filter; true: all of it initial error
    P_now = Phi @ P_at_mid @ Phi.T
    P_now[0] += Q
    P_now[1 + L.PART_PROCESS] += Q
    P_new, _ = _update(P_at_mid, Phi, H, R, R, np.zeros(m), P_now, np.zeros((n, m)))
    S = H @ P_mid @ H + R
    P_mid_post = P_mid - np.outer(P_mid @ H, H @ P_mid) / S          # textbook closed form
    np.testing.assert_allclose(P_new[0], Phi @ P_mid_post @ Phi.T + Q, rtol=1e-10, atol=1e-10)
    # the true parts with the world = the model: their sum is the filter's
    np.testing.assert_allclose(P_new[1:].sum(axis=0), P_new[0], rtol=1e-10, atol=1e-10)


def test_consider_update_matches_a_sample_monte_carlo_of_the_same_linear_system():
    """Filter ignores a bias c (h_c) and has the wrong R; the MC draws e, c, v and applies the
    filter's gain. Bound: relative error of a variance from N samples ~ sqrt(2 / N) (1.4 % at
    N = 10^4); 6 % is over four of those."""
    rng = np.random.default_rng(7)
    n, m, N = 3, 2, 10_000
    P0 = _random_spd(rng, n)
    C = np.diag([0.5, 2.0])
    H = np.array([1.0, -0.5, 0.3])
    h_c = np.array([0.8, -1.1])
    R_f, R_v = 0.4, 0.9
    P_at_mid = np.zeros((4, n, n))
    P_at_mid[0] = P0
    P_at_mid[1 + L.PART_INITIAL] = P0
    P_new, S_new = _update(P_at_mid, np.eye(n), H, R_f, R_v, h_c, P_at_mid.copy(),
                           np.zeros((n, m)))
    P_true = P_new[1:].sum(axis=0) + S_new @ C @ S_new.T
    e = rng.multivariate_normal(np.zeros(n), P0, size=N)
    c = rng.multivariate_normal(np.zeros(m), C, size=N)
    v = rng.normal(0.0, math.sqrt(R_v), size=N)
    K = P0 @ H / (H @ P0 @ H + R_f)
    z = e @ H + c @ h_c + v                       # measurement of the error state
    e_post = e - np.outer(z, K)
    P_mc = np.cov(e_post.T)
    np.testing.assert_allclose(np.diag(P_true), np.diag(P_mc), rtol=0.06)
    # the consider part is not negligible here (an analysis without it would fail above): the
    # filter's own P is visibly too small
    assert np.trace(P_new[0]) < 0.9 * np.trace(P_mc)


def test_expected_toa_sigma_and_detection_against_the_flight_estimator():
    """Photons drawn from the profile (sim.ground.templates.draw_profile_phases, an independent
    sampler) and estimated by the flight's ToaEstimator: its scatter against the Fisher sigma;
    the fraction of its H-test detections against `detection_probability` (the simulated H at
    the expected counts, 20 000 dwells) within the binomial 3 sigma of both, at B1821-24's
    default dwell (~21 source photons) and the 2.5e4 s dwell (~10.5). The former estimate (the
    analytic lower bound max_m P(Z^2_m >= threshold)) must fail the same check at ~10 photons."""
    from ephemeris.pulsars import load_catalogue
    from flightnav.toa import PulseTemplate, ToaEstimator
    from sim.analysis.lincov_toa import (H_TRIALS, detection_lower_bound, detection_probability,
                                         fisher_sigma_cycles)
    from sim.ground.templates import draw_profile_phases

    cat = load_catalogue()
    rng = np.random.default_rng(11)
    for name, n_src, n_bkg, trials in (("B1937+21", 700.0, 1050.0, 300),
                                        ("B1821-24", 21.1, 94.0, 600),
                                        ("B1821-24", 10.5, 47.0, 800)):
        prof = cat[name].profile
        tmpl = PulseTemplate.from_profile(prof, n=4096)
        est = ToaEstimator(tmpl, max_events=10_000)
        thetas, detected = [], 0
        for _ in range(trials):
            ns, nb = rng.poisson(n_src), rng.poisson(n_bkg)
            ph = np.concatenate([draw_profile_phases(prof, ns, rng), rng.random(nb)])
            r = est.estimate_phases(ph)
            detected += r.false_alarm <= est.max_false_alarm   # nan (no events): not detected
            if r.ok:
                thetas.append((r.theta_cycles + 0.5) % 1.0 - 0.5)
        p_mc = detected / trials
        p = detection_probability(tmpl, n_src, n_bkg)
        var = max(p * (1 - p), 0.01)
        sd = math.sqrt(var / trials + var / H_TRIALS)
        assert abs(p_mc - p) <= 3 * sd, (name, n_src, p_mc, p, sd)
        if name == "B1937+21":
            assert p > 0.999
            s_mc = float(np.std(thetas))
            s_f = fisher_sigma_cycles(tmpl, n_src, n_bkg)
            # std of a std from 300 draws: ~4 %; 12 % bound
            assert abs(s_mc / s_f - 1) < 0.12, (s_mc, s_f)
        else:
            assert 0.1 < p < 0.9
            p_lo = detection_lower_bound(tmpl, n_src, n_bkg)
            assert p_lo <= p + 3 * sd                         # it is a lower bound
            if n_src < 15:
                assert abs(p_mc - p_lo) > 3 * sd, (p_mc, p_lo)  # and loose at ~10 photons


def test_true_equals_filter_when_the_world_is_the_filters_model():
    q = 2.0e-15
    tau = 86400.0
    scn = _short(8.0, truth={"idealised": True, "cr_from_prior": True,
                             "unmodelled_accel_sigma_mps2": math.sqrt(q / (2 * tau)),
                             "unmodelled_accel_tau_s": tau},
                 uploads={"source": "truth_state"})
    # the Gaussian TOA model: the flight estimator's own errors on faint dwells are not the
    # sigma it states (`sim.analysis.lincov_toa_errors`; its own "true = filter" invariant, for
    # errors that are what the estimator states, is in tests/test_lincov_toa_errors.py)
    res = L.run_lincov(build_inputs(scn, toa_model="fisher"))
    assert res.consider_cov.size == 0
    assert sum(d.code == 1 for d in res.dwells) > 0
    np.testing.assert_allclose(pos_sigma_m(res.P_true), pos_sigma_m(res.P_filter), rtol=1e-9)


def test_reference_stms_equal_the_flight_state_model_stepped_per_cycle():
    from flightnav.state_model import StateModel
    from sim.analysis.lincov_reference import reference_stms

    inp = build_inputs(_short(3.0))
    cfg = inp.config
    model = StateModel(cfg, inp.ephemeris, 15)
    x0 = np.zeros(15)
    x0[:9] = inp.x_ref0
    K = 100
    xs, F = reference_stms(model, x0, inp.t0_s, cfg.cycle_s, K)
    x = x0.copy()
    for k in range(K):
        st, x_new, phi, _ = model.step(x, inp.t0_s + k * cfg.cycle_s, cfg.cycle_s)
        assert st == 0
        np.testing.assert_allclose(x_new[:6], xs[k + 1, :6], rtol=0, atol=1e-3)   # 1 mm
        # segments of 10 days against the flight's dwell-and-slew ones: each at the
        # propagator's own node rule, so they agree to its truncation, not bit for bit
        scale = np.maximum(np.abs(phi), 1e-3)
        assert np.max(np.abs(F[k] - phi) / scale) < 1e-5
        x = x_new.copy()


def test_summary_products_and_information_share():
    res = L.run_lincov(build_inputs(_short(20.0)))
    s = summary(res, every_days=5.0)
    assert abs(sum(s["information_share"].values()) - 1) < 1e-9
    assert abs(sum(s["error_budget_final"].values()) - 1) < 1e-9
    r = s["per_epoch"][-1]
    assert math.isclose(math.sqrt(sum(v * v for v in r["rtn_sigma_true_km"])),
                        r["pos_sigma_true_km"], rel_tol=1e-9)      # RTN is a rotation


def _xnav(*args, cwd=None):
    code = "import sys; from sim.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=cwd)


def test_covariance_command_bad_key_is_one_line_exit_2(tmp_path):
    p = _xnav("covariance", "--set", "instrument.area_m2=3", "--out", str(tmp_path))
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "area_m2" in p.stderr
    p = _xnav("covariance", "--set", "noequals", "--out", str(tmp_path))
    assert p.returncode == 2 and "SECTION.KEY=VALUE" in p.stderr


def test_trade_command_writes_a_table_with_area_improving_sigma(tmp_path):
    p = _xnav("trade", "--key", "area", "--values", "25,100", "--days", "20", "--no-plots",
              "--json", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    rows = out["rows"]
    assert [r["area"] for r in rows] == [25, 100]
    assert rows[1]["pos_sigma_true_km_final"] < rows[0]["pos_sigma_true_km_final"]
    assert (tmp_path / "trade.json").is_file()


@pytest.mark.parametrize("extra, names", [
    (["--values", ",".join(str(10 * i) for i in range(1, 300))], "--values x --values2"),
    (["--values", "50,100", "--knee-gain", "nan"], "--knee-gain"),
    (["--values", "50,100", "--requirement-km", "-3"], "--requirement-km"),
    (["--values", "50,100", "--set", "truth.manoeuvres=[{day=10.0, dv_mps=[0.05,0,0]}]"],
     "truth.manoeuvres")])
def test_trade_refuses_an_unbounded_sweep_and_nonsense_flags(tmp_path, extra, names):
    p = _xnav("trade", "--key", "area", *extra, "--no-plots", "--out", str(tmp_path))
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and names in p.stderr


def test_batched_products_equal_their_plain_forms():
    """The loop's and the result's reassociated products (`_congruence`, `consider_part`)
    against the plain numpy expressions they replace, to rounding."""
    rng = np.random.default_rng(5)
    M = rng.standard_normal((6, 6))
    P = np.stack([_random_spd(rng, 6) for _ in range(4)])
    X = np.ascontiguousarray(P.transpose(1, 0, 2))          # side by side, X[:, i] = P[i]
    np.testing.assert_allclose(L._congruence(M, X).transpose(1, 0, 2), M @ P @ M.T, rtol=1e-12,
                               atol=1e-12)
    res = L.run_lincov(build_inputs(_short(6.0)))
    S, C = res.S_nav, res.consider_cov
    ref = np.einsum("kim,mn,kjn->kij", S, C, S)
    np.testing.assert_allclose(res.consider_part(), ref, rtol=1e-12, atol=1e-12 * np.max(ref))
    idx = res.consider_groups[0][1]
    ref = np.einsum("kim,mn,kjn->kij", S[:, :, idx], C[np.ix_(idx, idx)], S[:, :, idx])
    np.testing.assert_allclose(res.consider_part(idx), ref, rtol=1e-12, atol=1e-12 * np.max(ref))
