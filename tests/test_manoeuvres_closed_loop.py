"""A burn in the closed loop moves the truth and the estimate alike (issue 14, phase 2).

Run A: the ground commands a burn (`[[uploads.manoeuvres]]`, zero execution error); the navigator
adds dv to its state and the truth is re-propagated from the burn during the run
(`sim.loop.burns`: spliced arcs). Run B: the same command reaches the navigator, but the truth
was propagated before the run with the same impulsive dv in its force model (`sim.truth.dynamics`'s own
`Manoeuvre`, one scipy DOP853 integration across the burn) and the run-time executor is off.
The truth of B is an independent path to the same physics (no splicing, no re-propagation), so
the innovations of A and B must agree to far below their own sigma, and the truth of A must carry
the commanded dv.
"""

from __future__ import annotations

import numpy as np
import pytest

import sim.loop.closed_loop as cl
from ephemeris.constants import DAY_S
from flightnav.status import MeasCode, RecordFlag
from sim.loop.closed_loop import simulate
from sim.loop.burns import BurnHost
from sim.scenario.schema import load

DV = [0.5, -0.2, 0.1]
NO_ERROR = {"sigma_mag_frac": 0.0, "sigma_point_mrad": 0.0, "sigma_fixed_mps": 0.0}


class _FilterOnlyHost(BurnHost):
    """The burns reach the filter only: the truth already has them (run B)."""

    def end_cycle(self, k, record) -> None:
        self.inner.end_cycle(k, record)
        self.nav.burns.take_commanded()


@pytest.mark.slow
def test_zero_error_burn_moves_truth_and_estimate_alike(monkeypatch):
    base = load("short_consistency").replace(scenario={"days": 6.0}, guidance=NO_ERROR)
    cycle_s = base.filter.cycle_s
    k_burn = int(np.ceil(3.0 * DAY_S / cycle_s))          # first cycle boundary from day 3
    burn_day = k_burn * cycle_s / DAY_S
    scn_a = base.replace(uploads={"manoeuvres": [{"day": 3.0, "dv_mps": DV}]})
    res_a = simulate(scn_a)
    scn_b = scn_a.replace(truth={"manoeuvres": [{"day": burn_day, "dv_mps": DV}]})
    monkeypatch.setattr(cl, "BurnHost", _FilterOnlyHost)
    res_b = simulate(scn_b)

    t_burn = res_a.world.t0_s + k_burn * cycle_s
    assert [b[0] for b in res_a.world.burns] == [t_burn] and res_b.world.burns == []
    # truth A carries the dv: velocity step across the burn, and A's truth equals B's
    _, v_minus = res_a.world.trajectory.state(np.array([t_burn - 1e-3]))
    _, v_plus = res_a.world.trajectory.state(np.array([t_burn]))
    assert np.allclose(v_plus - v_minus, DV, atol=1e-6)
    t_end = res_a.world.t_end_s
    ra, _ = res_a.world.trajectory.state(np.array([t_end]))
    rb, _ = res_b.world.trajectory.state(np.array([t_end]))
    assert np.linalg.norm(ra - rb) < 1.0                    # m, after 3 days and 0.55 m/s
    # the estimate moved alike: the same innovations, far below their sigma
    acc_a = res_a.records["meas_code"] == MeasCode.ACCEPTED
    acc_b = res_b.records["meas_code"] == MeasCode.ACCEPTED
    assert np.array_equal(acc_a, acc_b) and acc_a.sum() > 10
    after = acc_a & (np.arange(len(acc_a)) > k_burn)
    assert after.sum() >= 5
    ya, yb = res_a.records["meas_innov_m"][acc_a], res_b.records["meas_innov_m"][acc_b]
    sig = res_a.records["meas_innov_sigma_m"][acc_a]
    assert np.max(np.abs(ya - yb) / sig) < 1e-3
    assert np.all(res_a.records["status"][k_burn - 1] & RecordFlag.MANOEUVRE)


def test_scenario_refuses_a_manoeuvre_without_dv_and_guidance_off_the_cruise():
    """Boundary errors name the key: a `manoeuvre` telecommand needs [[uploads.manoeuvres]];
    onboard TCMs need the Mars cruise (its design gives the aim point)."""
    from ephemeris.timescales import MissionTime
    from sim.scenario.schema import ScenarioError, loads
    from sim.scenario.specs import navigator_config

    head = '[scenario]\nextends = "defaults"\nname = "m"\ndays = 2.0\n[trajectory]\nkind = "static"\n'
    with pytest.raises(ScenarioError,
                       match=r"uploads\.commands\[0\]\.command.*uploads\.manoeuvres"):
        loads(head + '[[uploads.commands]]\nday = 1.0\ncommand = "manoeuvre"\n')
    scn = loads(head + "[guidance]\nenabled = true\n")
    with pytest.raises(ValueError, match="guidance.enabled needs trajectory.kind = cruise_to_mars"):
        navigator_config(scn, MissionTime(0, 0.0))
