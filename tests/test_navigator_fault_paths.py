"""The navigator's less travelled paths, each against what its documentation promises: an
internal fault in a slew cycle (with a Sun limit), the EKF's refusals of a dwell's update, and a
state uplinked into the running navigator (`reinitialise`).

The world is the minimal one of `test_navigator_executive` (onboard propagator as the truth, a
perfect clock, an oracle TOA). References: for the fault, the same navigator run without it
(the executive's handler "goes on": the schedule, here one that excludes the pulsar nearest the
Sun, is the same cycle by cycle); for the refusals, the mapping the status codes document
(flightnav/status.py: NOT_PD and S_NOT_PD are a covariance that lost positive definiteness,
MeasCode.COVARIANCE_NOT_PD with Health.FAULT; any other failure of the update is TOA_FAILED),
each refusal logged with its pulsar and the measurement epoch; for the uplink, the docstrings of
`reinitialise` / `checkpoint.cold_start` (the uplinked x0 and P0 at the current cycle, the
direction angles back to their prior, the cycle count carried on, the schedule restarted).
"""

from __future__ import annotations

import numpy as np
import pytest

from flightnav.status import EkfStatus, Health, MeasCode, RecordFlag
from test_navigator_executive import (CYCLE_S, T0, Source, Truth, _sun_angles_deg,
                                      catalogue, eph, make_nav, run)  # noqa: F401 (fixtures)


def _sun_limited(eph, catalogue, truth):
    """A navigator whose Sun limit excludes the pulsar nearest the Sun, and that pulsar."""
    ang = _sun_angles_deg(eph, catalogue, truth)
    near = int(np.argmin(ang))
    limit = 0.5 * (ang[near] + np.min(np.delete(ang, near)))
    nav, toas = make_nav(eph, catalogue, truth, seed=3, sched_kw={"sun_exclusion_deg": float(limit)})
    nav.strict = False
    return nav, near


def test_an_internal_fault_in_a_slew_cycle_leaves_the_sun_limited_schedule_as_it_was(eph, catalogue):
    truth = Truth(eph, 5)
    n = 3 * 21 + 3
    ref_nav, near = _sun_limited(eph, catalogue, truth)
    ref = run(ref_nav, Source(truth), n)
    slews = np.flatnonzero(ref["target"] == -1)
    assert slews.size >= 2 and ref_nav.n_internal_faults == 0
    k_fault = int(slews[0])                   # the cycle after it starts the next dwell
    assert ref["target"][k_fault + 1] >= 0

    nav, _ = _sun_limited(eph, catalogue, truth)
    advance = nav.timing.advance

    def failing_advance(t_s):
        if nav.k == k_fault:
            raise RuntimeError("injected in a slew cycle")
        return advance(t_s)

    nav.timing.advance = failing_advance
    recs = run(nav, Source(truth), n)
    assert nav.n_internal_faults == 1 and nav.fault_counts == {"RuntimeError": 1}
    assert recs["status"][k_fault] & RecordFlag.INTERNAL_FAULT
    assert not np.any(np.delete(recs["status"], k_fault) & RecordFlag.INTERNAL_FAULT)
    assert list(recs["cycle"]) == list(range(n))
    # the next dwell starts where it would have, on the pulsar it would have: never `near`
    assert recs["target"].tolist() == ref["target"].tolist()
    assert near not in set(recs["target"].tolist())
    assert recs["health"][k_fault] == Health.FAULT
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == np.flatnonzero(ref["status"] & RecordFlag.DWELL_END).tolist()


@pytest.mark.parametrize("ekf_status, code, health", [
    (EkfStatus.NOT_PD, MeasCode.COVARIANCE_NOT_PD, Health.FAULT),
    (EkfStatus.S_NOT_PD, MeasCode.COVARIANCE_NOT_PD, Health.FAULT),
    (EkfStatus.BAD_INPUT, MeasCode.TOA_FAILED, None),
    (EkfStatus.PROPAGATION_FAILED, MeasCode.TOA_FAILED, None),
])
def test_an_update_the_ekf_refuses_is_a_logged_refusal_not_a_fault(eph, catalogue, ekf_status,
                                                                  code, health):
    truth = Truth(eph, 2)
    nav, _ = make_nav(eph, catalogue, truth, seed=5)
    nav.strict = False
    calls = []

    def refusing_update(*args, **kw):
        calls.append(kw.get("pulsar"))
        return ekf_status

    nav.ekf.update = refusing_update
    recs = run(nav, Source(truth), 21)
    assert calls == [0]                                     # the first dwell's one update
    rec = recs[19]
    assert rec["meas_code"] == code
    assert nav.n_internal_faults == 0 and not np.any(recs["status"] & RecordFlag.INTERNAL_FAULT)
    if health is not None:
        assert rec["health"] == health
    else:
        assert rec["health"] != Health.FAULT
    assert nav.n_accepted == 0 and nav.n_rejected == 1 and rec["n_rejected"] == 1
    assert rec["status"] & RecordFlag.MEAS_REJECTED and not rec["status"] & RecordFlag.MEAS_ACCEPTED
    # the covariance flag only for a covariance that lost positive definiteness
    assert bool(rec["status"] & RecordFlag.COV_NOT_PD) == (code == MeasCode.COVARIANCE_NOT_PD)
    e = nav.log.latest()
    assert e.size == 1 and e["code"][0] == code and e["pulsar"][0] == 0
    # logged at the measurement epoch: the grid epoch at mid-dwell, as in the record
    assert (e["t_sec"][0], e["t_frac"][0]) == (rec["meas_t_sec"], rec["meas_t_frac"])
    assert rec["meas_t_sec"] == T0.sec + 10 * CYCLE_S


def test_a_state_uplinked_into_the_running_navigator_restarts_the_filter_there(eph, catalogue):
    truth = Truth(eph, 3)
    nav, _ = make_nav(eph, catalogue, truth, seed=9)
    fresh, _ = make_nav(eph, catalogue, truth, seed=9)
    src = Source(truth)
    run(nav, src, 30)
    k = nav.k
    assert k == 30 and nav.target_index == 1       # mid-dwell on the second pulsar
    ns, n = nav.n_state, nav.n_filter
    x_up = truth.x0.copy()
    x_up[:3] = truth.traj.r_m[k] + np.array([1e3, -2e3, 5e2])
    x_up[3:6] = truth.traj.v_mps[k]
    P_up = np.diag(np.array([2e3] * 3 + [0.02] * 3 + [100.0, 1e-4, 0.05])[:ns] ** 2)
    i_true = truth.tdb_minus_tau(k * CYCLE_S)
    nav.reinitialise(x_up, P_up, i_true)
    assert nav.n_state_uplinks == 1 and nav.n_cold_starts == 0
    assert nav.k == nav.k_state == k                 # the cycle count carried on
    assert nav.ekf.x[:ns].tolist() == x_up[:ns].tolist()
    assert np.array_equal(nav.ekf.P[:ns, :ns], P_up)
    # the direction angles back to their prior: as a navigator just built with that config
    assert np.array_equal(nav.ekf.x[ns:], np.zeros(n - ns))
    assert np.array_equal(nav.ekf.P[ns:, ns:], fresh.ekf.P[ns:, ns:])
    assert np.all(nav.ekf.P[:ns, ns:] == 0.0)
    assert nav.tdb_minus_tau.value_s == i_true
    # the schedule restarted: a new dwell, of the next pulsar in the round robin, from cycle k
    assert nav.target_index == 2
    recs = run(nav, src, 21)
    assert list(recs["cycle"]) == list(range(k, k + 21))
    assert recs["target"][:20].tolist() == [2] * 20
    assert recs["status"][19] & RecordFlag.DWELL_END and recs["meas_code"][19] == MeasCode.ACCEPTED


def test_missed_pulses_of_every_pulsar_are_a_navigation_fault_that_inflates_the_covariance(
        eph, catalogue):
    """The first dwell of each of the three pulsars 900 km off (a 3 ms TOA bias: gate
    rejections) is a run of three misses across three pulsars, a navigation fault at the third
    dwell's end (flightnav/nav_fault_monitor.py). Reference: the same navigator and data with the
    monitor's run made unreachable; the difference of the two covariances in the fault cycle's
    record is the documented response alone, dv_sigma^2 = 100 m^2/s^2 per velocity axis and
    dv_sigma^2 * elapsed^2 per position axis, elapsed = the fault's state epoch (end of cycle
    61, 62 cycles from the start) minus the last accepted measurement's (none: the start)."""
    truth = Truth(eph, 4)
    n = 4 * 21

    def flown(fault_monitor_on):
        nav, toas = make_nav(eph, catalogue, truth, seed=2)
        for toa in toas:
            toa.bias_s = {0: 3e-3}
        if not fault_monitor_on:
            nav.nav_monitor.run_length = 10 ** 6
        return nav, run(nav, Source(truth), n)

    nav, recs = flown(True)
    ref_nav, ref = flown(False)
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [19, 40, 61, 82]
    assert recs["meas_code"][ends[:3]].tolist() == [MeasCode.GATE] * 3
    assert ref["meas_code"][ends[:3]].tolist() == [MeasCode.GATE] * 3
    assert np.flatnonzero(recs["status"] & RecordFlag.NAV_FAULT).tolist() == [61]
    assert not np.any(ref["status"] & RecordFlag.NAV_FAULT)
    assert recs["health"][61] == Health.FAULT and ref["health"][61] != Health.FAULT
    assert nav.nav_monitor.n_faults == 1 and ref_nav.nav_monitor.n_faults == 0
    elapsed = 62 * CYCLE_S
    assert nav.nav_monitor.last_fault_s == float(T0.to_seconds()) + elapsed
    diff = recs["P"][61] - ref["P"][61]
    want = np.zeros_like(diff)
    want[[0, 1, 2], [0, 1, 2]] = 100.0 * elapsed ** 2
    want[[3, 4, 5], [3, 4, 5]] = 100.0
    assert np.allclose(diff, want, rtol=1e-9, atol=1e-6)
    assert np.array_equal(recs["P"][60], ref["P"][60])       # nothing before the fault
    # the pulsars' rejection runs cleared (the models were not at fault): the reference keeps
    # the second and third pulsar's one rejection each
    assert nav.timing.consecutive_rejections.tolist() == [0, 0, 0]
    assert ref_nav.timing.consecutive_rejections.tolist()[1:] == [1, 1]
    # the inflated spread (1550 km per axis) is past the cycle-ambiguity limit: the next dwell
    # is refused until a state is uplinked, where the reference accepts it
    assert recs["meas_code"][82] == MeasCode.CYCLE_AMBIGUITY
    assert ref["meas_code"][82] == MeasCode.ACCEPTED
