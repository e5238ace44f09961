"""`xnav ensemble`: seeds parsing, the summary's figures against the runs it summarises."""

import json

import numpy as np
import pytest

from sim.loop import closed_loop, engines

from sim.scenario import schema as scenario
from sim.loop import ensemble as sim_ensemble
from sim.cli import ensemble as cli_ensemble
from sim.cli import main

real_member = sim_ensemble._ensemble_member


@pytest.mark.parametrize("text,seeds", [("3", [1, 2, 3]), ("4-6", [4, 5, 6]), ("2,9,5", [2, 9, 5])])
def test_seeds_parsing(text, seeds):
    assert cli_ensemble.parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["0", "x", "5-3", "1,1", "-2", "1,-4"])
def test_bad_seeds_are_errors(text):
    with pytest.raises(ValueError, match="--seeds"):
        cli_ensemble.parse_seeds(text)


def test_ensemble_summary_matches_single_runs(tmp_path, capsys):
    scn = scenario.load("short_consistency").replace(scenario={"days": 2.0})
    rc = main(["ensemble", "short_consistency", "--seeds", "2-3", "--days", "2",
               "--processes", "1", "--quiet", "--json", "--out", str(tmp_path / "ens")])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert [r["seed"] for r in s["runs"]] == [2, 3]
    # each run is the same as `xnav run --seed N` of that scenario
    for r in s["runs"]:
        one = closed_loop.simulate(scn.replace(scenario={"seed": r["seed"]})).summary
        assert r["pos_err_rms_km"] == one["pos_err_rms_km"]
        assert r["nis_mean"] == one["nis_mean"]
        assert s["world"] == one["world"] and s["world"]["kind"] == "idealised"
    pos = [r["pos_err_rms_km"] for r in s["runs"]]
    assert s["pos_err_rms_km_median"] == pytest.approx(np.median(pos))
    assert s["pos_err_rms_km_max"] == max(pos)
    lo, hi = s["nees_interval_95"]
    assert lo < s["nees_dof"] < hi
    assert 0.0 <= s["nees_fraction_inside"] <= 1.0 and 0.0 <= s["nis_fraction_inside"] <= 1.0
    saved = json.loads((tmp_path / "ens" / "ensemble.json").read_text())
    assert saved["runs"] == s["runs"]
    assert (tmp_path / "ens" / "ensemble_nees_nis.png").stat().st_size > 10_000
    # no aim, no arrival: no arrival products written with nothing in them
    assert not (tmp_path / "ens" / "arrival_ensemble.json").exists()
    assert not (tmp_path / "ens" / "bplane_delivery.png").exists()
    assert "arrival_ensemble.json not written" in s["arrival_note"]


# ---- engines at the CLI ------------------------------------------------------------------------

needs_dask = pytest.mark.skipif(not engines.dask_available(), reason="dask.distributed absent")


@needs_dask
@pytest.mark.slow
def test_ensemble_json_identical_process_and_dask(tmp_path):
    """Same seeds on the process pool and on a dask LocalCluster: ensemble.json byte-identical.
    (The reference is the process pool, whose members tests/test_engines.py checks against
    direct in-process calls; the seeds differ, so a dropped or reordered member shows.)"""
    files = {}
    for engine in ("process", "dask"):
        out = tmp_path / engine
        rc = main(["ensemble", "short_consistency", "--seeds", "2-3", "--days", "2",
                   "--engine", engine, "--processes", "2", "--quiet", "--out", str(out)])
        assert rc == 0
        files[engine] = (out / "ensemble.json").read_bytes()
    assert files["process"] == files["dask"]
    runs = json.loads(files["dask"])["runs"]
    assert [r["seed"] for r in runs] == [2, 3] and runs[0] != runs[1]


def test_zero_seeds_is_a_clear_error(capsys):
    assert main(["ensemble", "short_consistency", "--seeds", "0", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--seeds '0'" in err and "at least one" in err and "Traceback" not in err


def test_scheduler_needs_the_dask_engine(capsys):
    rc = main(["ensemble", "short_consistency", "--seeds", "2", "--scheduler", "tcp://x:1",
               "--quiet"])
    assert rc == 2
    assert "--scheduler tcp://x:1 needs --engine dask" in capsys.readouterr().err


@needs_dask
@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error(capsys):
    """Nothing listens on port 9 of localhost (discard): one line naming the address."""
    rc = main(["ensemble", "short_consistency", "--seeds", "2", "--days", "0.5",
               "--engine", "dask", "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "dask scheduler tcp://127.0.0.1:9: not reachable" in err and "Traceback" not in err


def _dies_on_seed_13(args, progress=None):
    import os

    if int(args[2]) == 13:
        os._exit(3)                      # the worker process ends without an answer
    return real_member(args, progress=progress)


def test_worker_death_names_the_seed_and_keeps_the_survivors(tmp_path, capsys, monkeypatch):
    """A member whose worker process dies (every attempt) is reported by seed, the exit status is
    non-zero, and the surviving member is written, equal to its own single run."""
    monkeypatch.setattr(sim_ensemble, "_ensemble_member", _dies_on_seed_13)
    out = tmp_path / "ens"
    rc = main(["ensemble", "short_consistency", "--seeds", "12,13", "--days", "1",
               "--engine", "process", "--processes", "2", "--quiet", "--out", str(out)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "member seed 13 failed: worker process died" in err
    assert "1 of 2 members failed (seeds 13)" in err
    saved = json.loads((out / "ensemble.json").read_text())
    assert saved["failed_seeds"] == [13]
    assert [r["seed"] for r in saved["runs"]] == [12]
    scn = scenario.load("short_consistency").replace(scenario={"days": 1.0, "seed": 12})
    assert saved["runs"][0]["pos_err_rms_km"] == closed_loop.simulate(scn).summary[
        "pos_err_rms_km"]


def test_progress_bar_moves_by_simulated_days():
    """With days, the bar's percentage is days done / total days (it moves while no member has
    finished yet) and the line counts finished members; without, members (xnav run's use)."""
    import io

    from sim.loop.progress import ProgressBar

    out = io.StringIO()
    bar = ProgressBar("ens", stream=out)
    bar.update(0, 4, 0.0, 8.0)
    bar.update(0, 4, 4.0, 8.0)            # two members half way: 50 %, none finished
    bar.update(4, 4, 8.0, 8.0)
    lines = out.getvalue().splitlines()
    assert " 50%" in lines[1] and "0/4 members, 4.0/8.0 days" in lines[1]
    assert "100%" in lines[2] and "4/4 members" in lines[2]
    plain = io.StringIO()
    ProgressBar("run", stream=plain).update(3, 4)
    assert " 75%" in plain.getvalue() and "members" not in plain.getvalue()
