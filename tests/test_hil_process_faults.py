"""HIL process faults: instrument killed or stopped, FSW host killed, on pipes and TCP.

The surviving side must report a status and one line (no traceback), the run must end in
bounded time (the instrument's heartbeat and the FSW host's watchdog), and the navigation
records received before the fault must be kept intact: bit for bit those of the in-process
closed loop for the same cycles (the same flight code run without processes; a consistency
check of the transport, not an independent truth).
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from hil_stub.harness import run_hil
from sim.loop import closed_loop

from sim.scenario import schema as scenario

# whole-process HIL runs that wait on heartbeats and watchdogs: CI runs them, the fast tier does not
pytestmark = pytest.mark.slow

KILL_AT = 8


@pytest.fixture(scope="module")
def scn():
    return scenario.load("short_consistency").replace(scenario={"days": 1.0})


@pytest.fixture(scope="module")
def reference(scn, tmp_path_factory):
    return closed_loop.simulate(scn, record_path=tmp_path_factory.mktemp("ref") / "ref.fits")


def _signal_at(which, sig, stamp):
    def hook(n, procs):
        if n == KILL_AT and not stamp:
            stamp.append(time.monotonic())
            os.kill(procs[which].pid, sig)
    return hook


def _records_intact(res, reference):
    n = len(res.records)
    assert KILL_AT <= n < len(reference.records)
    assert res.records.tobytes() == reference.records[:n].tobytes()


@pytest.mark.parametrize("link", ["pipe", "tcp"])
def test_instrument_killed(scn, reference, link):
    stamp = []
    res = run_hil(scn, link=link, watchdog_s=2.0,
                  on_cycle=_signal_at("instrument", signal.SIGKILL, stamp))
    assert res.status == "instrument_lost"
    assert "killed by SIGKILL" in res.error and "\n" not in res.error
    assert "Traceback" not in res.error
    _records_intact(res, reference)


def test_instrument_stopped_is_caught_by_the_watchdog_in_bounded_time(scn, reference):
    stamp = []
    t0 = time.monotonic()
    res = run_hil(scn, watchdog_s=1.5, cycle_timeout_s=10.0,
                  on_cycle=_signal_at("instrument", signal.SIGSTOP, stamp))
    after_stop_s = time.monotonic() - stamp[0]
    assert res.status == "instrument_lost" and "watchdog" in res.error
    assert after_stop_s < 8.0, f"{after_stop_s:.1f} s from SIGSTOP to the end (run {t0})"
    _records_intact(res, reference)


def test_fsw_host_killed(scn, reference):
    res = run_hil(scn, on_cycle=_signal_at("fsw", signal.SIGKILL, []))
    assert res.status == "fsw_lost"
    assert "FSW host process killed by SIGKILL" in res.error and "\n" not in res.error
    assert "Traceback" not in res.error
    _records_intact(res, reference)
    assert np.all(res.records["cycle"] == np.arange(len(res.records)))


@pytest.mark.parametrize("spec, seed", [
    ("drop=1.0", 1),
    ("drop=0.05,truncate=0.05,bitflip=0.05,garbage=0.05,duplicate=0.05,stall=0.02,stall_s=0.3",
     4),
])
def test_event_loss_accounting_is_exact_against_the_instrument_count(scn, spec, seed):
    """events sent (the instrument's own summary) = received + stale + lost on the link,
    and the FSW's copy of the instrument count (its last heartbeat) equals the summary's."""
    res = run_hil(scn, fault_spec=spec, fault_seed=seed, cycle_timeout_s=0.5, watchdog_s=3.0)
    assert res.status == "ok", res.error
    link, inst = res.link, res.instrument
    assert link["instrument_events_sent"] == inst["events_sent"] > 0
    assert (link["events_received"] + link["events_stale"] + link["events_lost_link"]
            == inst["events_sent"])
    if spec == "drop=1.0":
        assert link["events_received"] == 0 and link["events_lost_link"] == inst["events_sent"]
    else:
        assert 0 < link["events_lost_link"] < inst["events_sent"]
    assert link["uplinks_refused"] == 0
