"""The two-process HIL run: instrument process and FSW host process over a loopback link.

With a clean link the FSW must compute exactly what the in-process closed loop computes (the
packets carry the event bits unchanged and the host runs the same cycle protocol); with faults
the navigator must run every cycle and the telemetry must account for what the link did.
"""

import json

import numpy as np
import pytest

from hil_stub.harness import run_hil
from sim.loop import closed_loop

from sim.scenario import schema as scenario
DAYS = 1.0


@pytest.fixture(scope="module")
def scn():
    return scenario.load("short_consistency").replace(scenario={"days": DAYS})


@pytest.fixture(scope="module")
def reference(scn, tmp_path_factory):
    # the recording path makes the in-process loop pass uplinks through the same model codec
    # that carries them to the FSW host process
    return closed_loop.simulate(scn, record_path=tmp_path_factory.mktemp("ref") / "ref.fits")


@pytest.mark.slow  # two processes over pipe/TCP: CI runs it, the fast tier does not
@pytest.mark.parametrize("link,pace_s", [("pipe", 0.0), ("tcp", 0.01)])
def test_clean_link_equals_in_process_closed_loop_bit_for_bit(scn, reference, link, pace_s):
    res = run_hil(scn, link=link, pace_s=pace_s)
    n = closed_loop.n_cycles_for(scn)
    assert res.received_cycles == n == len(reference.records)
    assert res.records.tobytes() == reference.records.tobytes()
    assert res.summary["pos_err_rms_km"] == reference.summary["pos_err_rms_km"]
    assert res.summary["measurements_accepted"] > 0
    c = res.link
    assert c["events_received"] == res.instrument["events_sent"] > 0
    for k in ("sync_losses", "packets_lost", "duplicates", "events_lost", "cycle_timeouts",
              "stale_packets", "bytes_discarded"):
        assert c[k] == 0, k
    assert c["packets_ok"] == res.instrument["packets_sent"]
    if pace_s:      # a paced instrument spreads each cycle over pace_s: the host waits for it
        assert c["max_wait_us"] >= 0.9 * pace_s * 1e6


@pytest.mark.slow  # two processes over a faulted link: CI runs it, the fast tier does not
def test_faulted_link_navigator_keeps_running_and_reports(scn, reference, capsys):
    from sim.cli import main

    spec = ("drop=0.03,truncate=0.03,bitflip=0.03,garbage=0.03,duplicate=0.03,stall=0.03,"
            "stall_s=0.3")
    assert main(["hil", "short_consistency", "--days", str(DAYS), "--faults", spec,
                 "--fault-seed", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    inst, link, nav = out["instrument"], out["fsw_link"], out["nav"]
    n = closed_loop.n_cycles_for(scn)
    assert out["cycles"] == n and nav["cycles"] == n          # every cycle ran and reported
    for kind in ("drop", "truncate", "bitflip", "garbage", "duplicate", "stall"):
        assert inst[f"injected_{kind}"] >= 1, f"seed 4 must inject some {kind}"
    # the link layer saw them: every lost packet is a dropped, truncated or corrupted one
    lossy = inst["injected_drop"] + inst["injected_truncate"] + inst["injected_bitflip"]
    corrupting = inst["injected_truncate"] + inst["injected_bitflip"] + inst["injected_garbage"]
    assert 0 < link["packets_lost"] <= lossy
    assert 0 < link["sync_losses"] <= corrupting
    assert link["duplicates"] == inst["injected_duplicate"]
    assert link["bad_header"] + link["bad_crc"] + link["incomplete"] == link["sync_losses"]
    assert link["link_stalls"] >= 1          # silences of stall_s = 0.3 s > the host's 0.2 s
    # events: what arrived plus what the cycle-end marks say went missing is what was sent
    assert link["events_received"] < inst["events_sent"]
    if link["cycle_ends_missing"] == 0:
        assert link["events_received"] + link["events_lost"] == inst["events_sent"]
    # the navigator ran on: it still measures, and its solution stays near the clean one
    assert nav["measurements_accepted"] >= reference.summary["measurements_accepted"] - 2
    assert np.isfinite(nav["pos_err_rms_km"])
    assert abs(nav["pos_err_rms_km"] - reference.summary["pos_err_rms_km"]) < 5.0


def test_bad_link_choice_raises(scn):
    with pytest.raises(ValueError, match="link"):
        run_hil(scn, link="udp")
