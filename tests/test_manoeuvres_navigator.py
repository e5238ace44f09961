"""Manoeuvres and the information-driven schedule at the navigator level (issue 14, phase 2).

The world is the minimal one of `test_navigator_executive` (onboard propagator with the true Cr
as the truth, a perfect clock, an oracle TOA): what is checked is the executive's bookkeeping -
a failed TCM commands nothing and leaves the filter bit for bit as without guidance; a commanded
burn moves the estimate by exactly dv and adds the execution covariance (closed form of
`execution_covariance`, checked by its own tests); the information schedule never starts a dwell
on a Sun-excluded pulsar or on one whose timing model does not cover the dwell. The expected
geometry (pulsar-Sun angles) is computed here from the onboard ephemeris and the catalogue
directly, not through the scheduler.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from flightnav import interfaces as itf
from flightnav.config import GuidanceConfig
from flightnav.guidance import TargetingStatus, execution_covariance
from flightnav.navigator import Navigator
from flightnav.status import CommandKind, MeasCode, RecordFlag, UplinkCode
from test_navigator_executive import (CYCLE_S, NAMES, T0, Source, Truth, _sun_angles_deg,
                                      catalogue, eph, make_nav, run)  # noqa: F401 (fixtures)


def _with_guidance(nav, guidance: GuidanceConfig):
    """A navigator like `nav` (same inputs) with a guidance configuration."""
    cfg = dataclasses.replace(nav.config, guidance=guidance)
    new = Navigator(cfg, nav.pulsars, nav.ephemeris, _x0(nav), _p0(nav), toa_estimators=nav.toa,
                    model_error_s=lambda i, age: 1e-8)
    for p in NAMES:
        new.uplink(itf.TimingModelUpload(p, "model", T0, T0, T0 + 90 * DAY_S))
    return new


def _x0(nav):
    x = np.zeros(itf.NAV_STATE_DIM)
    x[:nav.n_state] = nav.ekf.x[:nav.n_state]
    return x


def _p0(nav):
    return nav.ekf.P[:nav.n_state, :nav.n_state].copy()


@pytest.mark.parametrize("aim_b_t_m, why", [(1.0e12, "aim beyond Mars' sphere of influence"),
                                            (5.0e6, "no Mars encounter from an Earth-like arc")])
def test_failed_targeting_returns_a_status_and_commands_nothing(eph, catalogue, aim_b_t_m, why):
    truth = Truth(eph, 2)
    base, toas = make_nav(eph, catalogue, truth)
    t_tcm = float(T0.to_seconds()) + 9.5 * CYCLE_S            # between G_9 and G_10
    g = GuidanceConfig(tcm_epochs_s=(t_tcm,), t_bplane_s=float(T0.to_seconds()) + 200 * DAY_S,
                       aim_b_t_m=aim_b_t_m, aim_b_r_m=0.0, sigma_fixed_mps=0.01)
    nav = _with_guidance(base, g)
    ref, _ = make_nav(eph, catalogue, truth)                  # same seed: same inputs, no TCM
    ref = _with_guidance(ref, GuidanceConfig())
    for toa_nav, n in ((nav, nav), (ref, ref)):
        for t in toa_nav.toa:
            t.nav_ref[0] = n
    recs = run(nav, Source(truth), 30)
    recs_ref = run(ref, Source(truth), 30)
    assert nav.burns.n_tcm_failed == 1 and nav.burns.n_tcm_ok == 0, why
    entry = nav.burns.log[0]
    assert entry.status != TargetingStatus.OK and np.all(entry.dv_mps == 0.0)
    assert nav.burns.take_commanded() == []
    flagged = np.flatnonzero(recs["status"] & RecordFlag.TCM_FAILED)
    assert list(flagged) == [9]      # cycle 9 ends at G_10, the first boundary after the epoch
    assert not np.any(recs["status"] & RecordFlag.MANOEUVRE)
    # nothing commanded: the estimate, covariance and schedule are those without guidance
    assert np.array_equal(recs["x"], recs_ref["x"]) and np.array_equal(recs["P"], recs_ref["P"])
    assert np.array_equal(recs["target"], recs_ref["target"])


def test_commanded_burn_moves_the_estimate_and_adds_the_execution_covariance(eph, catalogue):
    truth = Truth(eph, 2)
    base, _ = make_nav(eph, catalogue, truth)
    g = GuidanceConfig(sigma_mag_frac=0.02, sigma_point_rad=0.01, sigma_fixed_mps=0.003)
    nav = _with_guidance(base, g)
    for t in nav.toa:
        t.nav_ref[0] = nav
    dv = np.array([0.3, -0.4, 1.2])
    epoch = float(T0.to_seconds()) + 5 * CYCLE_S            # a cycle boundary: end of cycle 4
    bad = itf.Command(CommandKind.MANOEUVRE, dv_mps=(1.0, float("nan"), 0.0), epoch_s=epoch)
    assert nav.uplink(bad) == UplinkCode.BAD_MANOEUVRE
    assert nav.uplink(itf.Command(CommandKind.MANOEUVRE, dv_mps=tuple(dv), epoch_s=epoch)) == 0
    src = Source(truth)
    run(nav, src, 4)
    x_before, P_before = nav.ekf.x.copy(), nav.ekf.P.copy()
    # what the filter alone would do over cycle 4: the state model's own step
    st, x_prop, phi, _ = nav.model.step(x_before, float(T0.to_seconds()) + 4 * CYCLE_S, CYCLE_S)
    rec = run(nav, src, 1)[0]
    assert rec["status"] & RecordFlag.MANOEUVRE
    assert np.allclose(nav.ekf.x[3:6] - x_prop[3:6], dv, rtol=0, atol=1e-12)
    assert np.allclose(nav.ekf.x[0:3], x_prop[0:3], rtol=0, atol=1e-6)
    P_prop = phi @ P_before @ phi.T + nav.model.process_noise(CYCLE_S)
    added = nav.ekf.P[3:6, 3:6] - P_prop[3:6, 3:6]
    assert np.allclose(added, execution_covariance(dv, 0.02, 0.01, 0.003), rtol=1e-6, atol=1e-15)
    assert [(t, list(d)) for t, d in nav.burns.take_commanded()] == [(epoch, list(dv))]
    assert nav.target is None or nav.schedule.dwell_cycle == 0   # the running dwell was left


def test_information_schedule_never_picks_a_sun_excluded_or_expired_pulsar(eph, catalogue):
    truth = Truth(eph, 4)
    ang = _sun_angles_deg(eph, catalogue, truth)
    near = int(np.argmin(ang))
    limit = 0.5 * (ang[near] + np.min(np.delete(ang, near)))
    nav, _ = make_nav(eph, catalogue, truth, days_valid=1.0,
                      sched_kw={"order": "information", "sun_exclusion_deg": float(limit),
                                "max_holdoff_dwells": 2})
    others = [i for i in range(3) if i != near]
    expiring, kept = others[0], others[1]
    # the kept pulsar gets a 90-day model (the later upload wins); the expiring one keeps 1 day
    nav.uplink(itf.TimingModelUpload(NAMES[kept], "model", T0, T0, T0 + 90 * DAY_S))
    recs = run(nav, Source(truth), int(3.5 * DAY_S / CYCLE_S))
    tgt = recs["target"]
    assert near not in set(tgt.tolist())
    starts = np.flatnonzero((tgt >= 0) & (np.concatenate([[-1], tgt[:-1]]) != tgt))
    expiry_s = 1.0 * DAY_S
    for k in starts:
        if tgt[k] == expiring:      # its dwell must end within its model's validity
            assert k * CYCLE_S + nav.schedule.n_dwell * CYCLE_S <= expiry_s + 1e-6
    assert expiring in set(tgt.tolist()) and kept in set(tgt.tolist())
    assert np.all(tgt[int(expiry_s / CYCLE_S) + 1:][tgt[int(expiry_s / CYCLE_S) + 1:] >= 0]
                  == kept)
    ends = (recs["status"] & RecordFlag.DWELL_END) > 0
    assert np.all(recs["meas_code"][ends] == MeasCode.ACCEPTED)
    assert nav.schedule.info.n_choices == len(starts)
