"""Faults in closed loop: instrument gap, outlier dwell, expired timing model, bad scenario file."""

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from flightnav import interfaces as itf
from flightnav.load import model_from_text
from flightnav.status import CommandKind, Health, MeasCode, RecordFlag
from sim.loop import closed_loop
from sim.scenario import schema as scenario
from sim.truth.world import record_epochs_s
from sim.cli import main


def _short(**changes):
    return scenario.load("short_consistency").replace(**changes)


def _days(res):
    return (record_epochs_s(res.records) - res.world.t0_s) / DAY_S


def _along_sigma_m(res):
    n = res.world.pulsars["B1937+21"].unit_vector_icrf
    return np.sqrt(np.einsum("i,kij,j->k", n, res.records["P"][:, 0:3, 0:3], n))


def test_instrument_gap_coasts_and_recovers():
    res = closed_loop.simulate(_short(scenario={"days": 9.0, "seed": 11},
                                      faults={"instrument_gaps_days": [[2.0, 6.0]]}))
    rec, t = res.records, _days(res)
    codes = rec["meas_code"]
    in_gap = (t > 2.3) & (t < 6.0)
    # no photons: every dwell ending inside the gap is refused for lack of events, none accepted
    assert np.all(codes[in_gap & (codes != 0)] == MeasCode.TOO_FEW_EVENTS)
    assert np.sum(in_gap & (codes == MeasCode.TOO_FEW_EVENTS)) >= 10
    sig = _along_sigma_m(res)
    k_start = np.flatnonzero(t >= 2.0)[0]
    k_end = np.flatnonzero(t <= 6.0)[-1]
    # the covariance grows while coasting (pure prediction over four days) ...
    assert sig[k_end] > 1.5 * sig[k_start]
    # ... and measurements resume after the gap and pull it back down
    after = (t > 6.0) & (codes == MeasCode.ACCEPTED)
    assert after.sum() >= 8
    assert sig[-1] < 0.7 * sig[k_end]
    # the estimate stayed statistically sound through it (errors inside 4 sigma per axis)
    err = res.errors[:, :3]
    assert np.all(np.abs(err[-20:]) < 4 * rec["sigma"][-20:, :3])
    # filter health flagged the coast is not required (coast limit 10 d) but status stays sane
    assert np.all(rec["health"][t > 8.0] != Health.FAULT)


def test_outlier_dwell_is_rejected_by_the_gate():
    scn = _short(scenario={"days": 4.0, "seed": 12},
                 faults={"outlier_dwells": [6], "outlier_shift_us": 150.0})
    res = closed_loop.simulate(scn)
    rec = res.records
    meas = np.flatnonzero(rec["meas_code"] != 0)
    codes = rec["meas_code"][meas]
    assert codes[6] == MeasCode.GATE
    assert rec["meas_nis"][meas[6]] > 100.0          # 150 us = 45 km against a ~0.3 km sigma
    assert np.all(codes[np.arange(codes.size) != 6] == MeasCode.ACCEPTED)
    assert res.summary["measurements_rejected"] == {"gate": 1}
    # the state is not pulled by the outlier: same dwell, no fault, state error stays small
    clean = closed_loop.simulate(scn.replace(faults={"outlier_dwells": []}))
    k = meas[6]
    assert abs(rec["x"][k, 0] - clean.records["x"][k - 1, 0]) < 1e3 + abs(
        clean.records["x"][k, 0] - clean.records["x"][k - 1, 0])


def test_expired_timing_model_refuses_dwells():
    res = closed_loop.simulate(_short(scenario={"days": 4.0, "seed": 13},
                                      uploads={"interval_days_ms": 100.0,
                                               "validity_days_ms": 1.5}))
    rec, t = res.records, _days(res)
    codes = rec["meas_code"]
    assert np.all(codes[(t < 1.4) & (codes != 0)] == MeasCode.ACCEPTED)
    late = (t > 1.6) & (codes != 0)
    assert late.sum() >= 10
    assert np.all(codes[late] == MeasCode.MODEL_EXPIRED)
    assert res.summary["measurements_rejected"]["model_expired"] == int(late.sum())


def test_no_uploads_means_no_model():
    res = closed_loop.simulate(_short(scenario={"days": 1.0}, uploads={"enabled": False}))
    codes = res.records["meas_code"]
    assert np.all(codes[codes != 0] == MeasCode.NO_MODEL)


def test_invalid_scenario_file_names_the_key(tmp_path, capsys):
    bad = tmp_path / "broken_scenario.toml"
    bad.write_text(scenario.packaged_path("short_consistency").read_text()
                   .replace("area_cm2 = 200.0", "area_cm2 = -200.0"))
    assert main(["run", str(bad), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "broken_scenario.toml" in err and "instrument.area_cm2" in err and "> 0" in err
    with pytest.raises(scenario.ScenarioError, match="instrument.area_cm2"):
        scenario.load(bad)


def test_suspend_command_coasts_and_is_replayed(tmp_path):
    """A telecommand from the scenario reaches the navigator, is recorded, and replays."""
    from sim.loop.record import load_recording

    scn = _short(scenario={"days": 3.0, "seed": 14},
                 uploads={"commands": [{"day": 1.0, "command": "suspend_observations"},
                                       {"day": 2.0, "command": "resume_observations"}]})
    path = tmp_path / "cmd.fits"
    res = closed_loop.simulate(scn, record_path=path)
    rec, t = res.records, _days(res)
    idle = (t > 1.05) & (t < 1.95)
    assert np.all(rec["status"][idle] & RecordFlag.IDLE)
    assert np.all(rec["meas_code"][idle] == 0)
    assert np.any(rec["meas_code"][t > 2.5] == MeasCode.ACCEPTED)
    loaded = load_recording(path, model_from_text)
    cmds = [it for _, it in loaded.uplinks if isinstance(it, itf.Command)]
    assert [c.kind for c in cmds] == [CommandKind.SUSPEND_OBSERVATIONS, CommandKind.RESUME_OBSERVATIONS]
    again = closed_loop.replay_records(loaded)
    assert again.tobytes() == rec.tobytes()
