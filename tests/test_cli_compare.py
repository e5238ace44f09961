"""`xnav compare RUN_A RUN_B`: the table holds each run's own summary.json figures (read back
here with json) and their difference; the plots are written only with --out; a folder that is
not a run is refused in one line."""

import json

import pytest

from sim.cli import main
from tests.cli_errors import one_line_error


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cmp")
    for name, seed in (("a", "1"), ("b", "2")):
        assert main(["run", "--days", "6", "--seed", seed, "--out", str(base / name),
                     "--no-plots", "--quiet"]) == 0
    return base


def test_the_table_is_the_two_summaries(two_runs, capsys, tmp_path):
    capsys.readouterr()
    assert main(["compare", str(two_runs / "a"), str(two_runs / "b"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["plots"] == []
    sa = json.loads((two_runs / "a" / "summary.json").read_text())
    sb = json.loads((two_runs / "b" / "summary.json").read_text())
    row = out["table"]["position error RMS"]
    assert row["a"] == sa["pos_err_rms_km"] and row["b"] == sb["pos_err_rms_km"]
    assert row["b_minus_a"] == pytest.approx(sb["pos_err_rms_km"] - sa["pos_err_rms_km"])
    assert out["table"]["velocity error RMS"]["a"] == pytest.approx(sa["vel_err_rms_mps"] * 1e3)
    assert out["table"]["seed"]["b"] == 2
    # both runs are of the default cruise, whose [truth] is the realistic world
    assert out["worlds"] == ["realistic", "realistic"]
    assert main(["compare", str(two_runs / "a"), str(two_runs / "b"), "--out",
                 str(tmp_path / "c")]) == 0
    text = capsys.readouterr().out
    assert "position error RMS [km]" in text
    assert "(realistic world)" in text and "different worlds" not in text
    for png in ("compare_position_error.png", "compare_nis.png"):
        assert (tmp_path / "c" / png).stat().st_size > 10_000


def test_a_folder_that_is_not_a_run_is_one_line(two_runs, capsys, tmp_path):
    err = one_line_error(capsys, ["compare", str(tmp_path), str(two_runs / "b")])
    assert "no summary.json" in err
    err = one_line_error(capsys, ["compare", str(tmp_path / "none"), str(two_runs / "b")])
    assert "no such directory" in err


def test_runs_of_two_worlds_are_said_to_differ(two_runs, capsys, tmp_path):
    # B's summary.json edited to the idealised world (read back by json): the table must say so
    import shutil

    b = tmp_path / "b"
    shutil.copytree(two_runs / "b", b)
    summary = json.loads((b / "summary.json").read_text())
    summary["world"]["kind"] = "idealised"
    (b / "summary.json").write_text(json.dumps(summary))
    capsys.readouterr()
    assert main(["compare", str(two_runs / "a"), str(b)]) == 0
    text = capsys.readouterr().out
    assert "(idealised world)" in text and "different worlds" in text


@pytest.mark.parametrize("where", ["a", "a/sub", "."])
def test_plots_may_not_go_into_or_around_a_run_folder(two_runs, capsys, where):
    # the rule of sim/cli/paths.py (no output equals, holds or sits inside an input), which
    # `xnav compare --out` broke: the run folders stay as `xnav run` wrote them
    before = sorted(p.name for p in (two_runs / "a").iterdir())
    err = one_line_error(capsys, ["compare", str(two_runs / "a"), str(two_runs / "b"),
                                  "--out", str(two_runs / where)])
    assert "--out" in err and "may not overwrite or hold an input" in err
    assert sorted(p.name for p in (two_runs / "a").iterdir()) == before


def test_each_curve_is_its_own_runs_data(two_runs, monkeypatch, tmp_path):
    # the plotted data against each run's CSVs read here with csv and numpy: A's curves are A's,
    # B's are B's (a copy-paste that plotted A twice kept the PNG's size and passed before)
    import csv

    import numpy as np

    from sim.analysis import compare

    drawn = {}

    def keep_lines(plt, fig, ax, ylabel, title, path):
        for line in ax.get_lines():
            drawn[(title, line.get_label())] = np.asarray(line.get_ydata(), float)
        plt.close(fig)
        return str(path)

    monkeypatch.setattr(compare, "_finish", keep_lines)
    a, b = compare.load_run(two_runs / "a"), compare.load_run(two_runs / "b")
    compare.figures(tmp_path, a, b)
    for run, name in ((a, "a"), (b, "b")):
        with open(two_runs / name / "truth_errors.csv") as f:
            rows = list(csv.DictReader(f))
        err_km = np.linalg.norm([[float(r[f"err_r_{x}_m"]) for x in "xyz"] for r in rows],
                                axis=1) / 1e3
        np.testing.assert_allclose(drawn[("position error, A and B", f"{run['name']}: |error|")],
                                   np.maximum(err_km, 1e-6), rtol=1e-12)
        with open(two_runs / name / "timeline.csv") as f:
            nis = [float(r["meas_nis"]) for r in csv.DictReader(f) if r["meas_reason"] == "accepted"]
        label = next(k for k in drawn if k[0] == "NIS, A and B" and k[1].startswith(run["name"]))
        np.testing.assert_allclose(drawn[label], nis, rtol=1e-12)
