"""Navigation-fault monitor: gate rejections across pulsars are the filter's fault.

References: the dwell-outcome sequences are written out by hand (what a manoeuvre or a bad model
looks like in a round robin); in closed loop the truth is the simulator's, with an impulsive
manoeuvre the filter is not told of (`[truth] manoeuvres`, integrated by the truth propagator).
"""

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from flightnav.nav_fault_monitor import NavFaultMonitor
from flightnav.status import MeasCode, RecordFlag, SuspectReason
from sim.loop import closed_loop
from sim.scenario import schema as scenario
from sim.truth.world import record_epochs_s

G, A, R = MeasCode.GATE, MeasCode.ACCEPTED, MeasCode.CYCLE_AMBIGUITY


def _feed(mon, seq):
    return [mon.report(i, c) for i, c in seq]


def test_round_robin_rejections_across_pulsars_are_a_navigation_fault():
    mon = NavFaultMonitor(3)
    assert _feed(mon, [(0, A), (1, G), (2, G), (0, G)]) == [False, False, False, True]
    assert mon.n_faults == 1


def test_one_pulsar_rejected_alone_is_not_a_navigation_fault():
    mon = NavFaultMonitor(3)
    # pulsar 0 fails three times in a row, the others pass: its model, not the state
    assert not any(_feed(mon, [(0, G), (1, A), (0, G), (2, A), (0, G), (0, G)]))
    assert mon.n_faults == 0


def test_pulses_not_found_count_like_gate_rejections():
    mon = NavFaultMonitor(3)
    T = MeasCode.TOA_FAILED
    assert _feed(mon, [(1, T), (2, G), (0, T)]) == [False, False, True]


def test_smeared_pulses_count_like_pulses_not_found():
    mon = NavFaultMonitor(3)
    M = MeasCode.TEMPLATE_MISMATCH
    assert _feed(mon, [(1, M), (2, M), (0, M)]) == [False, False, True]


def test_one_pulsar_missing_its_pulse_between_acceptances_is_not_a_fault():
    mon = NavFaultMonitor(3)
    T = MeasCode.TOA_FAILED
    assert not any(_feed(mon, [(0, A), (1, T), (2, A), (0, A), (1, T), (2, A)]))


def test_refusals_neither_extend_nor_end_a_run():
    mon = NavFaultMonitor(3)
    assert _feed(mon, [(0, G), (1, R), (2, G), (0, G)]) == [False, False, False, True]


def test_response_inflates_position_and_velocity():
    mon = NavFaultMonitor(3, dv_sigma_mps=10.0)
    P = np.eye(8)
    mon.respond(P, elapsed_s=1.0e4, t_s=5.0)
    assert P[0, 0] == pytest.approx(1.0 + (10.0 * 1.0e4) ** 2)
    assert P[4, 4] == pytest.approx(1.0 + 100.0) and P[6, 6] == 1.0
    assert mon.last_fault_s == 5.0


def _cruise(**changes):
    return scenario.load_default().replace(scenario={"days": 60.0, "seed": 2}, **changes)


@pytest.mark.slow
def test_unannounced_manoeuvre_is_flagged_as_a_navigation_fault_not_a_model_fault():
    day = 40.0
    dv = [6.0, -6.0, 5.3]                                      # |dv| = 10.0 m/s
    res = closed_loop.simulate(_cruise(truth={"manoeuvres": [{"day": day, "dv_mps": dv}]}))
    rec = res.records
    days = (record_epochs_s(rec) - res.world.t0_s) / DAY_S
    flagged = days[(rec["status"] & RecordFlag.NAV_FAULT) != 0]
    assert flagged.size >= 1
    # flagged within three dwells of the manoeuvre (dwell + slew 5.25e4 s each): the first may
    # still pass, the next two miss their pulses
    assert day < flagged[0] < day + 4 * 5.25e4 / DAY_S + 0.05
    ff = res.summary["flight_faults"]
    assert ff["n_nav_faults"] >= 1 and ff["n_state_uplinks"] >= 1
    # no pulsar's model was blamed for the filter's fault
    assert not (rec["status"][days > day] & RecordFlag.MODEL_SUSPECT).any()
    # after the ground's state uplink the error comes back to the a priori level and below
    err_km = np.linalg.norm(res.errors[:, :3], axis=1) / 1e3
    assert np.median(err_km[days > days[-1] - 5.0]) < 3 * 10.0 * np.sqrt(3)


def test_a_faint_pulsar_missed_then_one_outlier_is_not_a_fault():
    """The default cruise's day-164 sequence (B1821-24's faint pulse not found, then one
    J0437-4715 gate outlier, then acceptances) is ordinary bad luck, not a lost state."""
    mon = NavFaultMonitor(3)
    T, G = MeasCode.TOA_FAILED, MeasCode.GATE
    assert not any(_feed(mon, [(1, T), (2, G), (0, A), (1, T), (2, A)]))
    assert mon.n_faults == 0
