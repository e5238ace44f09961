"""TCM targeting (flightnav.guidance) on the real 2026 Earth-Mars cruise design.

Independent check: where the craft really arrives is computed with the truth propagator
(sim.truth.dynamics: scipy DOP853, rtol 1e-12, full DE421, separate force code), with the commanded delta-v
applied as a truth manoeuvre; the aim point is the B-plane of the unperturbed design flown by the
same truth, and the closest approach is found on the truth trajectory by scipy's bounded scalar
minimiser (no conic formulas). The onboard side uses the onboard Chebyshev ephemeris and
flightnav's Picard propagator with the truth's Cr, so the figures measure the guidance, not the
force-model error (with the onboard a-priori Cr 1.2 instead of 1.3 the truth misses by ~280 km:
the navigator must estimate the SRP scale).
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ephemeris.constants import DAY_S
from ephemeris.onboard import OnboardEphemeris
from flightnav.bplane import planet_relative_bplane
from flightnav.dynamics import Dynamics
from flightnav.guidance import BPlaneTargeter, TargetingConfig, TargetingStatus
from flightnav.propagator import FixedStepPropagator
from sim.truth.cruise_design import load_design
from sim.truth.dynamics import Manoeuvre, TruthForceModel, default_positions, propagate_truth

DV_PERTURB_MPS = np.array([0.6, -0.5, 0.6]) / np.linalg.norm([0.6, -0.5, 0.6])   # 1 m/s


@pytest.fixture(scope="module")
def case():
    d = load_design()
    assert d is not None, "sim/data/cruise_2026.json missing"
    c = {"r0": np.array(d["r0_m"]), "v0": np.array(d["v0_mps"]), "t0": d["t_start_s"],
         "t_b": d["t_end_s"], "t_tcm": d["departure_s"] + 15 * DAY_S}
    de = default_positions()
    im = de.bodies.index("mars")
    c["de"], c["im"], c["mu"] = de, im, float(de.gm_m3s2[im])
    tr0 = propagate_truth(c["r0"], c["v0"], c["t0"], c["t_b"] + 4 * DAY_S, TruthForceModel())
    c["aim"] = _truth_bplane(c, tr0)
    c["aim_rp_m"], c["aim_tca_s"] = _closest_approach(c, tr0)
    r, v = tr0.state(c["t_tcm"])
    c["x_tcm"] = np.concatenate([r, v + DV_PERTURB_MPS])     # the craft after a 1 m/s error
    eph = OnboardEphemeris.load_default()
    c["prop"] = FixedStepPropagator(Dynamics(eph, area_to_mass_m2kg=0.01, cr=1.3))
    return c


def _truth_bplane(c, traj):
    nb = len(c["de"].bodies)
    rb, vb = np.zeros((nb, 3)), np.zeros((nb, 3))
    c["de"].posvel_into(c["t_b"], rb, vb)
    r, v = traj.state(c["t_b"])
    return planet_relative_bplane(r, v, rb[c["im"]], vb[c["im"]], c["mu"])


def _closest_approach(c, traj):
    de, im = c["de"], c["im"]

    def dist(t):
        return float(np.linalg.norm(traj.position(t) - de.positions(t)[im]))

    t = np.linspace(c["t_b"], c["t_b"] + 4 * DAY_S, 2001)
    k = int(np.argmin([dist(tt) for tt in t]))
    res = minimize_scalar(dist, bounds=(t[k - 1], t[k + 1]), method="bounded",
                          options={"xatol": 1e-3})
    return res.fun, res.x


def _fly(c, dv_corr, t_end=None):
    force = TruthForceModel(manoeuvres=(Manoeuvre(c["t_tcm"], tuple(DV_PERTURB_MPS + dv_corr)),))
    return propagate_truth(c["r0"], c["v0"], c["t0"], t_end or c["t_b"] + 4 * DAY_S, force)


@pytest.mark.parametrize("target_time", [False, True])
def test_tcm_brings_truth_back_to_aim(case, target_time):
    """1 m/s error at L+15 d: the TCM puts the TRUE B-plane (and, targeted, arrival time) on the
    aim to <= 1 km (1 s); without it the truth misses by ~13000 km."""
    c = case
    uncorrected = _truth_bplane(c, _fly(c, np.zeros(3)))
    miss0 = math.hypot(uncorrected.b_dot_t_m - c["aim"].b_dot_t_m,
                       uncorrected.b_dot_r_m - c["aim"].b_dot_r_m)
    assert miss0 > 1.0e6
    cfg = TargetingConfig(target_time=target_time)
    aim_t = c["t_b"] + c["aim"].time_to_periapsis_s
    res = BPlaneTargeter(c["prop"], cfg).solve(c["x_tcm"], c["t_tcm"], c["t_b"], c["aim"].b_dot_t_m,
                                               c["aim"].b_dot_r_m, aim_t)
    assert res.status == TargetingStatus.OK and res.iterations <= 5
    assert 0.1 < np.linalg.norm(res.dv_mps) < 2.0
    traj = _fly(c, res.dv_mps)
    got = _truth_bplane(c, traj)
    miss_km = math.hypot(got.b_dot_t_m - c["aim"].b_dot_t_m,
                         got.b_dot_r_m - c["aim"].b_dot_r_m) / 1e3
    assert miss_km <= 1.0
    rp, tca = _closest_approach(c, traj)
    assert abs(rp - c["aim_rp_m"]) <= 1.0e3          # real periapsis distance, geometric
    if target_time:
        assert abs(tca - c["aim_tca_s"]) <= 1.0
        assert abs(res.dv_mps @ DV_PERTURB_MPS + 1.0) < 0.05   # undoes the error almost exactly
    print(f"target_time={target_time}: {res.iterations} iterations, dv {res.dv_mps} "
          f"|dv| {np.linalg.norm(res.dv_mps):.4f} m/s, truth B-plane miss {miss_km * 1e3:.3f} m, "
          f"r_p miss {abs(rp - c['aim_rp_m']):.2f} m, t_ca miss {tca - c['aim_tca_s']:.2f} s")


def test_unreachable_aim_commands_nothing(case):
    """B.R of 1e8 km is outside any Mars encounter: UNREACHABLE, zero dv, no iteration."""
    c = case
    res = BPlaneTargeter(c["prop"]).solve(c["x_tcm"], c["t_tcm"], c["t_b"], c["aim"].b_dot_t_m,
                                          1.0e11)
    assert res.status == TargetingStatus.UNREACHABLE
    assert np.all(res.dv_mps == 0.0) and res.iterations == 0


def test_dv_limit_commands_nothing(case):
    """The 1 m/s error needs ~0.64 m/s; with a 0.1 m/s limit the status is DV_LIMIT, dv zero."""
    c = case
    res = BPlaneTargeter(c["prop"], TargetingConfig(dv_max_mps=0.1)).solve(
        c["x_tcm"], c["t_tcm"], c["t_b"], c["aim"].b_dot_t_m, c["aim"].b_dot_r_m)
    assert res.status == TargetingStatus.DV_LIMIT
    assert np.all(res.dv_mps == 0.0)


def test_no_encounter_and_propagation_failure(case):
    """A state reversed in velocity never reaches Mars (NO_ENCOUNTER); a B-plane epoch past the
    onboard ephemeris fails the propagation; an iteration limit of 1 is NOT_CONVERGED. None
    commands a delta-v."""
    c = case
    tg = BPlaneTargeter(c["prop"])
    x_away = c["x_tcm"].copy()
    x_away[3:6] *= -1.0
    aim = (c["aim"].b_dot_t_m, c["aim"].b_dot_r_m)
    res = tg.solve(x_away, c["t_tcm"], c["t_b"], *aim)
    assert res.status == TargetingStatus.NO_ENCOUNTER and np.all(res.dv_mps == 0.0)
    res = tg.solve(c["x_tcm"], c["t_tcm"], c["t_tcm"] + 4000 * DAY_S, *aim)
    assert res.status == TargetingStatus.PROPAGATION_FAILED and np.all(res.dv_mps == 0.0)
    res = BPlaneTargeter(c["prop"], TargetingConfig(max_iter=1)).solve(
        c["x_tcm"], c["t_tcm"], c["t_b"], *aim)
    assert res.status == TargetingStatus.NOT_CONVERGED and np.all(res.dv_mps == 0.0)
    res = tg.solve(c["x_tcm"][:5], c["t_tcm"], c["t_b"], *aim)
    assert res.status == TargetingStatus.BAD_ARGUMENT


def test_seven_state_propagator_same_dv(case):
    """With the SRP scale as a 7th state (cr 1, k 1.3, as the navigator may carry it) the
    targeting gives the same delta-v as the 6-state Cr-1.3 propagator (to 1e-6 m/s)."""
    c = case
    aim = (c["aim"].b_dot_t_m, c["aim"].b_dot_r_m)
    res6 = BPlaneTargeter(c["prop"]).solve(c["x_tcm"], c["t_tcm"], c["t_b"], *aim)
    prop7 = FixedStepPropagator(Dynamics(c["prop"].dynamics.ephemeris, area_to_mass_m2kg=0.01,
                                         cr=1.0), estimate_srp_scale=True)
    res7 = BPlaneTargeter(prop7).solve(np.append(c["x_tcm"], 1.3), c["t_tcm"], c["t_b"], *aim)
    assert res6.status == res7.status == TargetingStatus.OK
    assert np.allclose(res6.dv_mps, res7.dv_mps, atol=1e-6)


def test_no_encounter_while_still_approaching_from_beyond_the_limit(case):
    """A B-plane epoch 30 days after the TCM: the craft is still approaching Mars but more
    than max_encounter_distance_m (3e9 m) away (the truth trajectory and DE421 say so here):
    no encounter, whatever the approach direction; nothing commanded."""
    c = case
    t_early = c["t_tcm"] + 30 * DAY_S
    tr = propagate_truth(c["x_tcm"][:3], c["x_tcm"][3:6], c["t_tcm"], t_early + DAY_S,
                         TruthForceModel())
    r, v = tr.state(t_early)
    nb = len(c["de"].bodies)
    rb, vb = np.zeros((nb, 3)), np.zeros((nb, 3))
    c["de"].posvel_into(t_early, rb, vb)
    rel_r, rel_v = r - rb[c["im"]], v - vb[c["im"]]
    assert np.linalg.norm(rel_r) > TargetingConfig().max_encounter_distance_m
    assert float(rel_r @ rel_v) < 0.0                       # approaching
    aim = (c["aim"].b_dot_t_m, c["aim"].b_dot_r_m)
    res = BPlaneTargeter(c["prop"]).solve(c["x_tcm"], c["t_tcm"], t_early, *aim)
    assert res.status == TargetingStatus.NO_ENCOUNTER and np.all(res.dv_mps == 0.0)
