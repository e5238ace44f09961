"""Hostile inputs, HIL peers: a stopped flight-host process ends the run in bounded time.

The flight host watches the instrument (heartbeat and watchdog: a SIGSTOPped instrument ends
the run in < 8 s, tests/test_hil_process_faults.py); the ground now watches the flight host the
same way. Before, a SIGSTOPped flight host held `xnav hil` for ever: it is alive, so its
telemetry pipe never closes. Truth: the kernel's own process state (/proc/PID/stat after
SIGSTOP and SIGCONT of a real child process).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hil_stub.harness import process_stopped, run_hil
from sim.scenario import schema as scenario

STOP_AT = 8


def test_process_stopped_reads_the_kernel_state():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        assert not process_stopped(child.pid)
        os.kill(child.pid, signal.SIGSTOP)
        deadline = time.monotonic() + 5.0
        while not process_stopped(child.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert process_stopped(child.pid)
        os.kill(child.pid, signal.SIGCONT)
        deadline = time.monotonic() + 5.0
        while process_stopped(child.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not process_stopped(child.pid)
    finally:
        child.kill()
        child.wait()


@pytest.mark.slow
def test_flight_host_stopped_is_caught_in_bounded_time():
    scn = scenario.load("short_consistency").replace(scenario={"days": 1.0})
    stamp = []

    def stop_fsw(n, procs):
        if n == STOP_AT and not stamp:
            stamp.append(time.monotonic())
            os.kill(procs["fsw"].pid, signal.SIGSTOP)
    res = run_hil(scn, watchdog_s=1.5, cycle_timeout_s=10.0, on_cycle=stop_fsw)
    after_stop_s = time.monotonic() - stamp[0]
    assert res.status == "fsw_lost", res.error
    assert "FSW host process stopped (SIGSTOP)" in res.error and "\n" not in res.error
    assert after_stop_s < 8.0, f"{after_stop_s:.1f} s from SIGSTOP to the end"
    n = len(res.records)
    assert STOP_AT <= n and np.all(res.records["cycle"] == np.arange(n))
