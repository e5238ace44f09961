"""HIL flight-host kill and restart: the FSW host process is SIGKILLed at a reset day and a new
one restores the checkpoint file the dead one kept (or cold-starts) and runs to the end.

Truth reference: the position errors are taken against the simulator's truth trajectory
(`world.truth_states`, the numerically integrated truth the filter never sees), as in the other
HIL tests. The bit-for-bit comparisons with the in-process closed loop's reset at the same cycle
are consistency checks of the two hosts (the same flight code run without processes), not an
independent truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from flightnav.status import CheckpointStatus, RecordFlag
from hil_stub.fsw_restart import load_checkpoint, store_checkpoint
from hil_stub.harness import run_hil
from hil_stub.restart_plan import resets_as_run
from sim.loop import closed_loop
from sim.scenario import schema as scenario
from sim.cli import main

DAYS = 2.0
KILL_DAY = 1.0
CHECKPOINT_DAYS = 0.25          # 11 cycles of 2000 s: the restore predicts across up to 10


@pytest.fixture(scope="module")
def scn():
    return scenario.load("short_consistency").replace(
        scenario={"days": DAYS}, faults={"checkpoint_every_days": CHECKPOINT_DAYS})


@pytest.fixture(scope="module")
def uninterrupted(scn):
    res = run_hil(scn)
    assert res.status == "ok", res.error
    return res


def _killed(scn, mode, link="pipe"):
    s = scn.replace(faults={"reset_days": [KILL_DAY], "reset_checkpoint": mode})
    return s, run_hil(s, link=link)


def _pos_err_km(res):
    truth = res.world.truth_states(res.records)
    return np.linalg.norm(res.records["x"][:, 0:3] - truth[:, 0:3], axis=1) / 1e3


def _flags(res, bit):
    return np.flatnonzero(res.records["status"].astype(np.int64) & int(bit))


def _closed_loop_twin(scn_run, res, tmp_path):
    """The in-process closed loop with its resets at the cycles the HIL host restarted at."""
    return closed_loop.simulate(resets_as_run(scn_run, res.restarts),
                                record_path=tmp_path / "twin.fits")


def _events_add_up(res):
    link, inst = res.link, res.instrument
    assert link["instrument_events_sent"] == inst["events_sent"] > 0
    assert (link["events_received"] + link["events_stale"] + link["events_lost_link"]
            == inst["events_sent"])
    assert res.restarts[0]["events_dropped_at_sync"] <= link["events_stale"]


@pytest.mark.slow
def test_killed_fsw_host_restores_its_checkpoint_and_keeps_the_accuracy(scn, uninterrupted,
                                                                         tmp_path):
    """Restored from the checkpoint file: the run completes, the first record of the new host
    carries RESTORED, the records before the kill are those of the uninterrupted run, and the
    position error (vs the simulator's truth) over the rest of the run stays within 1.2x of the
    uninterrupted run's over the same cycles (the closed loop's reset criterion, issue 13; the
    restored filter only misses the measurements between its checkpoint and the kill)."""
    s, res = _killed(scn, "last")
    assert res.status == "ok", res.error
    n = len(uninterrupted.records)
    assert res.received_cycles == n and np.all(res.records["cycle"] == np.arange(n))
    (r,) = res.restarts
    k_now, every = r["k_now"], r["k_now"] - r["checkpoint_cycle"]
    assert r["restore_status"] == CheckpointStatus.OK and not r["cold_start"]
    assert r["kill_cycle"] <= k_now < n and 0 <= every < 11
    assert list(_flags(res, RecordFlag.RESTORED)) == [k_now]
    assert len(_flags(res, RecordFlag.COLD_START)) == 0
    assert res.records[:k_now].tobytes() == uninterrupted.records[:k_now].tobytes()
    rms = np.sqrt(np.mean(_pos_err_km(res)[k_now:] ** 2))
    rms_ref = np.sqrt(np.mean(_pos_err_km(uninterrupted)[k_now:] ** 2))
    assert rms <= 1.2 * rms_ref, (rms, rms_ref)
    _events_add_up(res)
    twin = _closed_loop_twin(s, res, tmp_path)
    assert twin.records.tobytes() == res.records.tobytes()


@pytest.mark.slow  # two processes over TCP: CI runs it, the fast tier does not
def test_corrupted_checkpoint_file_gives_a_counted_cold_start_over_tcp(scn, tmp_path):
    """One byte of the checkpoint file flipped: refused by its CRC, a cold start from the
    ground's state uplink, flagged COLD_START once and reported; the run completes, and its
    position error right after the cold start is inside the a priori 3-sigma (30 km per axis,
    the draw the ground state is made of, against the simulator's truth)."""
    s, res = _killed(scn, "corrupted", link="tcp")
    assert res.status == "ok", res.error
    (r,) = res.restarts
    assert r["checkpoint_file_found"] and r["restore_status"] == CheckpointStatus.BAD_CRC
    assert r["cold_start"] and r["checkpoint_cycle"] == -1
    k_now = r["k_now"]
    assert list(_flags(res, RecordFlag.COLD_START)) == [k_now]
    assert len(_flags(res, RecordFlag.RESTORED)) == 0
    assert res.received_cycles == len(res.records) == int(round(DAYS * 86400 / 2000))
    assert _pos_err_km(res)[k_now] < 3 * 30.0 * np.sqrt(3)
    _events_add_up(res)
    twin = _closed_loop_twin(s, res, tmp_path)
    assert twin.records.tobytes() == res.records.tobytes()


def test_checkpoint_store_is_atomic_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "ck.bin"
    assert load_checkpoint(path) is None
    store_checkpoint(path, b"first")
    store_checkpoint(path, b"second blob")
    assert load_checkpoint(path) == b"second blob"
    assert [p.name for p in tmp_path.iterdir()] == ["ck.bin"]


def test_records_after_the_kill_signal_are_kept_and_the_outage_goes_to_the_restart():
    """The killed host may have sent more records before the signal landed: they are kept, and
    the kill-to-record time is taken at the next host's first record only."""
    import os
    import subprocess
    import sys
    import types

    from flightnav.interfaces import NAV_SOLUTION_DTYPE
    from hil_stub import event_packets as ep
    from hil_stub.harness import _Telemetry

    plan = types.SimpleNamespace(done=[], kill_due=lambda k: k == 4)
    tel = _Telemetry(10, plan, None, None)
    writer = ep.PacketWriter()
    rec = np.zeros((), dtype=NAV_SOLUTION_DTYPE)

    def host(cycles):
        r, w = os.pipe()
        for k in cycles:
            rec["cycle"] = k
            os.write(w, writer.nav_solution(rec))
        os.close(w)
        return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]), r

    proc, r = host(range(0, 7))             # records 5 and 6 were on their way at the kill
    assert tel.collect(proc, proc, r) is True
    os.close(r)
    assert proc.wait(timeout=10) == -9 and tel.first_missing() == 7
    plan.done.append({})
    proc2, r2 = host(range(7, 10))
    assert tel.collect(proc2, proc2, r2) is False
    os.close(r2)
    proc2.kill()
    proc2.wait()
    assert tel.got.all() and plan.done[0]["outage_s"] >= 0.0


@pytest.mark.parametrize("argv, pattern", [
    (["--kill-fsw-at-day", "2"], r"--kill-fsw-at-day 2: not inside the run .* 0 < D < 2 days"),
    (["--kill-fsw-at-day", "nan"], r"--kill-fsw-at-day nan: not inside the run"),
    (["--kill-fsw-at-day", "-1"], r"--kill-fsw-at-day -1: not inside the run"),
    (["--kill-fsw-at-day", "0.01"], r"--kill-fsw-at-day 0.01: .* of its 86 cycles of 2000 s"),
    (["--kill-fsw-at-day", "1e300"], r"--kill-fsw-at-day 1e\+300: not inside the run"),
])
def test_bad_kill_day_is_one_line_naming_the_flag_and_limit(argv, pattern, capsys):
    import re

    assert main(["hil", "--days", str(DAYS), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert re.search(pattern, err), err
