"""Flight products of `xnav run` and `xnav replay`: trajectory.oem (CCSDS OEM with covariance),
the UTC column of timeline.csv, and `--json` on both commands.

Independent references: the OEM is parsed by the `oem` package (PyPI `oem`, CCSDS 502.0-B-3),
not by our reader; the UTC column is parsed back by astropy (UTC -> TDB with its own leap-second
table) and compared with the record's TDB seconds.
"""

import csv
import json

import numpy as np
from astropy.time import Time

from sim.loop import closed_loop

from sim.scenario import schema as scenario
from sim.cli import main
from sim.truth.world import record_epochs_s

J2000_TDB = Time("2000-01-01T12:00:00", scale="tdb")


def _oem_segment(path):
    from oem import OrbitEphemerisMessage

    return next(iter(OrbitEphemerisMessage.open(str(path)).segments))


def test_run_oem_states_and_covariances_equal_the_records(tmp_path):
    scn = scenario.load("short_consistency").replace(scenario={"days": 1.0, "seed": 5})
    res = closed_loop.run_scenario(scn, tmp_path, plots=False)
    seg = _oem_segment(tmp_path / "trajectory.oem")
    md = seg.metadata
    assert (md["CENTER_NAME"], md["REF_FRAME"], md["TIME_SYSTEM"]) == (
        "SOLAR SYSTEM BARYCENTER", "ICRF", "TDB")
    states, covs = list(seg.states), list(seg.covariances)
    rec = res.records
    assert len(states) == len(covs) == len(rec) > 20
    t_oem_s = np.array([(Time(s.epoch).tdb - J2000_TDB).to_value("s") for s in states])
    # OEM epochs carry microseconds (the `oem` package's precision)
    assert np.max(np.abs(t_oem_s - record_epochs_s(rec))) < 1.0e-6
    xv = np.array([np.concatenate([s.position, s.velocity]) for s in states]) * 1e3
    assert np.allclose(xv, rec["x"][:, :6], rtol=1e-14, atol=0.0)   # KVN keeps 15 digits
    cov = np.array([c.matrix for c in covs]) * 1e6
    p = rec["P"][:, :6, :6]
    scale = np.sqrt(np.einsum("nii,njj->nij", p, p))                 # sqrt(P_ii P_jj)
    assert np.max(np.abs(cov - p) / scale) < 1e-13
    assert res.outputs["oem"].endswith("trajectory.oem")


def test_cli_json_replay_identical_and_utc_column(tmp_path, capsys):
    live, again, rec = tmp_path / "live", tmp_path / "replay", tmp_path / "run.fits"
    assert main(["run", "short_consistency", "--days", "1", "--seed", "5", "--out", str(live),
                 "--record", str(rec), "--no-plots", "--quiet", "--json"]) == 0
    run_out = json.loads(capsys.readouterr().out)
    assert run_out["oem"] == str(live / "trajectory.oem") and run_out["cycles"] > 20
    assert main(["replay", str(rec), "--out", str(again), "--quiet", "--json"]) == 0
    rep_out = json.loads(capsys.readouterr().out)
    assert rep_out["timeline"] == str(again / "timeline.csv")
    assert (live / "timeline.csv").read_bytes() == (again / "timeline.csv").read_bytes()
    a, b = _oem_segment(live / "trajectory.oem"), _oem_segment(again / "trajectory.oem")
    assert [tuple(s.position) + tuple(s.velocity) for s in a.states] == \
        [tuple(s.position) + tuple(s.velocity) for s in b.states]
    with open(live / "timeline.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t_s = np.array([int(r["t_sec"]) + float(r["t_frac"]) for r in rows])
    t_utc = Time([r["t_utc"] for r in rows], scale="utc", format="isot")
    back_s = (t_utc.tdb - J2000_TDB).to_value("s")
    assert np.max(np.abs(back_s - t_s)) < 0.6e-3          # written with milliseconds
    assert list(rows[0])[:5] == ["cycle", "t_sec", "t_frac", "t_days", "t_utc"]


def test_trajectory_json_writes_no_png_unless_asked(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["trajectory", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plot"] is None
    assert not list(tmp_path.glob("*.png"))
    assert main(["trajectory", "--json", "--out", "c.png"]) == 0
    assert json.loads(capsys.readouterr().out)["plot"] == "c.png"
    assert (tmp_path / "c.png").is_file()
