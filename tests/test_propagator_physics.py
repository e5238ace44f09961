"""Fixed-step propagator: two-body invariants to the integrator's order, STM against central
differences, Liouville (det Phi = 1), symplecticity, TDB - tau, agreement with the truth."""

import numpy as np
import pytest

from ephemeris.constants import AU_M, DAY_S, GM_SUN_M3S2
from fakes import SunOnly
from flightnav.dynamics import Dynamics
from flightnav.propagator import FixedStepPropagator, PropagationStatus

MU = GM_SUN_M3S2


def two_body(srp=False, relativity=False):
    return Dynamics(SunOnly(), area_to_mass_m2kg=0.02, cr=1.3, srp=srp, relativity=relativity)


def eccentric_state():
    # perihelion at 1 AU, e = 0.2, inclined 10 degrees
    rp = AU_M
    e = 0.2
    vp = np.sqrt(MU * (1 + e) / rp)
    inc = np.radians(10.0)
    return np.array([rp, 0.0, 0.0, 0.0, vp * np.cos(inc), vp * np.sin(inc)])


def invariants(x):
    r, v = x[0:3], x[3:6]
    return 0.5 * v @ v - MU / np.linalg.norm(r), np.cross(r, v)


@pytest.fixture(scope="module")
def onboard():
    from ephemeris.onboard import OnboardEphemeris
    return OnboardEphemeris.load_default()


@pytest.mark.parametrize("method,steps,order", [("rk4", (2 * DAY_S, DAY_S), 4),
                                                ("rk8", (8 * DAY_S, 4 * DAY_S), 8)])
def test_two_body_energy_and_angular_momentum_errors_fall_at_the_method_order(method, steps, order):
    x0 = eccentric_state()
    e0, h0 = invariants(x0)
    dt = 240 * DAY_S
    errs = []
    for h in steps:
        p = FixedStepPropagator(two_body(), step_s=h, method=method)
        st, x, _, _ = p.propagate(x0, 0.0, dt, with_stm=False)
        assert st == PropagationStatus.OK
        e1, h1 = invariants(x)
        errs.append((abs(e1 - e0) / abs(e0), np.linalg.norm(h1 - h0) / np.linalg.norm(h0)))
    for k in range(2):
        ratio = errs[0][k] / errs[1][k]
        # halving the step divides the error by about 2**order (order 4: 16, order 8: 256)
        assert 2 ** order / 3 < ratio < 2 ** order * 3, (method, k, ratio, errs)


def test_picard_conserves_two_body_invariants_to_roundoff_over_a_year():
    x0 = eccentric_state()
    e0, h0 = invariants(x0)
    p = FixedStepPropagator(two_body())
    st, x, _, _ = p.propagate(x0, 0.0, 360 * DAY_S, with_stm=False, n_steps=12)
    assert st == PropagationStatus.OK
    e1, h1 = invariants(x)
    assert abs(e1 - e0) / abs(e0) < 1e-12
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-12


@pytest.mark.parametrize("method,step", [("picard", 30 * DAY_S), ("rk8", 0.5 * DAY_S)])
def test_stm_liouville_and_symplectic_for_hamiltonian_forces(method, step):
    # gravity + SRP (a central 1/r^2 repulsion) derive from a potential: Phi is symplectic
    p = FixedStepPropagator(two_body(srp=True), step_s=step, method=method)
    st, _, phi, _ = p.propagate(eccentric_state(), 0.0, 60 * DAY_S, with_stm=True,
                                n_steps=p.n_steps_for(60 * DAY_S))
    assert st == PropagationStatus.OK
    J = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.eye(3), np.zeros((3, 3))]])
    # nondimensional velocity v T (T = 60 days) makes the blocks comparable; D J D = T J keeps
    # the symplectic condition
    D = np.diag([1.0] * 3 + [60 * DAY_S] * 3)
    phis = D @ phi @ np.linalg.inv(D)
    assert abs(np.linalg.det(phi) - 1.0) < 1e-10
    assert np.max(np.abs(phis.T @ J @ phis - J)) < 1e-10


def _fd_stm(p, x0, t0, dt, eps):
    n = x0.size
    fd = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = eps[k]
        xp = p.propagate(x0 + e, t0, dt, False, p.n_steps_for(dt))[1].copy()
        xm = p.propagate(x0 - e, t0, dt, False, p.n_steps_for(dt))[1].copy()
        fd[:, k] = (xp - xm) / (2 * eps[k])
    return fd


def _block_error(a, b, blocks):
    worst = 0.0
    for i in blocks:
        for j in blocks:
            ref = np.max(np.abs(b[i, j]))
            if ref > 0:
                worst = max(worst, np.max(np.abs(a[i, j] - b[i, j])) / ref)
    return worst


@pytest.mark.parametrize("method,step", [("picard", 30 * DAY_S), ("rk8", 0.5 * DAY_S)])
def test_stm_matches_central_differences_with_all_forces(onboard, method, step):
    dyn = Dynamics(onboard, srp=True, relativity=True)
    p = FixedStepPropagator(dyn, step_s=step, method=method, estimate_srp_scale=True)
    t0 = 8.6e8
    re, ve = onboard.posvel("earth", t0)
    x0 = np.concatenate([re + [1e9, 1e9, 0.0], ve + [2e3, 2e3, 500.0], [1.0]])
    dt = 30 * DAY_S
    st, _, phi, _ = p.propagate(x0, t0, dt, True, p.n_steps_for(dt))
    assert st == PropagationStatus.OK
    phi = phi.copy()
    fd = _fd_stm(p, x0, t0, dt, [100.0] * 3 + [1e-3] * 3 + [1e-3])
    blocks = (slice(0, 3), slice(3, 6))
    assert _block_error(phi, fd, blocks) < 1e-6
    # SRP-scale column (d r / d k and d v / d k)
    assert np.allclose(phi[0:6, 6], fd[0:6, 6], rtol=1e-5, atol=1e-6 * np.max(np.abs(fd[0:6, 6])))
    assert np.allclose(phi[6], np.eye(7)[6])


def test_srp_scale_one_equals_the_six_state_propagation(onboard):
    dyn = Dynamics(onboard)
    p6 = FixedStepPropagator(dyn)
    p7 = FixedStepPropagator(dyn, estimate_srp_scale=True)
    t0 = 8.6e8
    re, ve = onboard.posvel("earth", t0)
    x6 = np.concatenate([re + 1e9, ve + 2e3])
    _, a, pa, ta = p6.propagate(x6, t0, 30 * DAY_S)
    _, b, pb, tb = p7.propagate(np.append(x6, 1.0), t0, 30 * DAY_S)
    assert np.array_equal(a, b[0:6]) and ta == tb
    assert np.allclose(pa, pb[0:6, 0:6], rtol=1e-11, atol=1e-11 * np.max(np.abs(pa)))


def test_tdb_minus_tau_on_a_circular_orbit_grows_at_the_constant_rate():
    from flightnav.dynamics import proper_time_rate_minus_one, tdb_minus_tau_rate

    r = 1.5 * AU_M
    x0 = np.array([r, 0, 0, 0, np.sqrt(MU / r), 0])
    rate = tdb_minus_tau_rate(proper_time_rate_minus_one(x0[0:3], x0[3:6], np.zeros((1, 3)),
                                                        np.array([MU])))
    for method, step in (("picard", 10 * DAY_S), ("rk8", DAY_S)):
        p = FixedStepPropagator(two_body(), step_s=step, method=method)
        st, _, _, dtau = p.propagate(x0, 0.0, 100 * DAY_S)
        assert st == PropagationStatus.OK
        assert np.isclose(dtau, rate * 100 * DAY_S, rtol=1e-9)
        assert -0.06 < dtau < -0.04      # about -0.5 ms per day at 1.5 AU (docs/physics.md 2)


def test_backward_propagation_returns_to_the_start(onboard):
    dyn = Dynamics(onboard)
    p = FixedStepPropagator(dyn)
    t0 = 8.6e8
    re, ve = onboard.posvel("earth", t0)
    x0 = np.concatenate([re + 1e9, ve + 2e3])
    _, x1, _, d1 = p.propagate(x0, t0, 60 * DAY_S)
    x1 = x1.copy()
    _, x2, _, d2 = p.propagate(x1, t0 + 60 * DAY_S, -60 * DAY_S)
    assert np.linalg.norm(x2[0:3] - x0[0:3]) < 0.01
    assert np.linalg.norm(x2[3:6] - x0[3:6]) < 1e-8
    assert abs(d1 + d2) < 1e-13


def test_agrees_with_the_truth_propagator_over_30_days(onboard):
    from sim.truth.dynamics import TruthForceModel, propagate_truth
    from sim.truth.cruise_design import load_design

    d = load_design()
    t0 = d["t_start_s"]
    x0 = np.concatenate([d["r0_m"], d["v0_mps"]])
    dyn = Dynamics(onboard, area_to_mass_m2kg=0.01, cr=1.2)
    force = TruthForceModel(cr=1.2, area_to_mass_m2kg=0.01, bodies=tuple(onboard.bodies))
    ref = propagate_truth(x0[0:3], x0[3:6], t0, t0 + 30 * DAY_S, force, onboard)
    for method, step in (("picard", 30 * DAY_S), ("rk8", 0.5 * DAY_S)):
        p = FixedStepPropagator(dyn, step_s=step, method=method)
        st, x, _, dtau = p.propagate(x0, t0, 30 * DAY_S, with_stm=False)
        assert st == PropagationStatus.OK
        assert np.linalg.norm(x[0:3] - ref.state(t0 + 30 * DAY_S)[0]) < 1.0
        assert abs(dtau - ref.tdb_minus_tau_s(t0 + 30 * DAY_S)) < 1e-12


def test_deterministic_bits(onboard):
    dyn = Dynamics(onboard)
    t0 = 8.6e8
    re, ve = onboard.posvel("earth", t0)
    x0 = np.concatenate([re + 1e9, ve + 2e3])
    a = [FixedStepPropagator(dyn).propagate(x0, t0, 30 * DAY_S)[1].copy() for _ in range(2)]
    assert np.array_equal(a[0], a[1])


@pytest.mark.parametrize("r_au", [1.0, 30.0])
def test_picard_converges_for_cycle_and_long_intervals_near_and_far(onboard, r_au):
    # the paper's static cases sit at 1 and 30 AU; the navigator propagates 1000 s cycles
    dyn = Dynamics(onboard)
    x = np.array([0.6 * r_au * AU_M, 0.8 * r_au * AU_M, 0.0, 3e4, 0.0, 1e3])
    for dt in (1000.0, 10 * DAY_S):
        p = FixedStepPropagator(dyn)
        st, xn, phi, _ = p.propagate(x, 8.6e8, dt, True, p.n_steps_for(dt))
        assert st == PropagationStatus.OK and p.last_iterations <= 8
        # short arcs: nearly straight-line motion
        if dt == 1000.0:
            assert np.linalg.norm(xn[0:3] - (x[0:3] + x[3:6] * dt)) < 0.1 * r_au ** -2 * dt ** 2
