"""Fuzz findings, `xnav compare` (benchmarks/fuzzing/compare.py), on two short runs:

- a summary figure that is a JSON boolean or string was read with float(): `false` as 0,
  "nan" as NaN, "1_000" as 1000; now refused as not a number, naming the folder's summary.json;
- a CSV row with a cell more was read with the extra cell dropped (which column a value belongs
  to is then unknown); one with a cell fewer was an IndexError traceback; a timeline of its
  header alone an IndexError (a float array used as an index); now each is one line naming
  the file (and the line);
- a refusal of a summary value named the scenario, not the folder.

References: the `json` module's types (a JSON number is int or float, not bool), a hand split
of the same CSV per RFC 4180 (every record has the header's cell count), and the fuzz oracle,
which sees each of these.
"""

from __future__ import annotations

import json
import shutil

import pytest

from benchmarks.fuzzing import compare as fuzz_compare
from sim.cli import main


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cmp_fuzz")
    for seed in ("1", "2"):
        assert main(["run", "short_consistency", "--days", "0.5", "--seed", seed, "--out",
                     str(base / seed), "--no-plots", "--quiet"]) == 0
    return base / "1", base / "2"


def _copy(runs, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    shutil.copytree(runs[0], a)
    shutil.copytree(runs[1], b)
    return a, b


def _error(capsys, a, b) -> str:
    assert main(["compare", str(a), str(b), "--json"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    return lines[0]


@pytest.mark.parametrize("value", ["false", "true", "\"nan\"", "\"1_000\"", "[1]"])
def test_a_summary_figure_not_a_json_number_is_refused(runs, tmp_path, capsys, value):
    a, b = _copy(runs, tmp_path)
    s = json.loads((b / "summary.json").read_text())
    s["pos_err_max_km"] = json.loads(value)
    (b / "summary.json").write_text(json.dumps(s))
    assert isinstance(json.loads(value), (bool, str, list))       # json: not a number
    err = _error(capsys, a, b)
    assert f"{b}/summary.json" in err and "pos_err_max_km" in err


@pytest.mark.parametrize("edit", ["more", "fewer"])
def test_a_ragged_csv_row_is_refused_naming_the_line(runs, tmp_path, capsys, edit):
    a, b = _copy(runs, tmp_path)
    path = a / "truth_errors.csv"
    lines = path.read_text().splitlines()
    lines[3] = lines[3] + ",0" if edit == "more" else lines[3].rsplit(",", 1)[0]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError):                     # RFC 4180: not a table either
        fuzz_compare.rfc4180_table(path)
    err = _error(capsys, a, b)
    assert f"{path}, line 4" in err


def test_a_timeline_of_its_header_alone_is_one_line(runs, tmp_path, capsys):
    a, b = _copy(runs, tmp_path)
    for name in ("timeline.csv", "truth_errors.csv"):
        path = a / name
        path.write_text(path.read_text().splitlines()[0] + "\n")
    assert main(["compare", str(a), str(b), "--json"]) == 0    # no rows: an empty run, read
    out = json.loads(capsys.readouterr().out)
    assert fuzz_compare.table_wrong(a, b, out) == "" and fuzz_compare.columns_wrong(a) == ""


def test_the_oracle_sees_a_boolean_read_as_a_number(runs, tmp_path, monkeypatch):
    from sim.analysis import compare

    a, b = _copy(runs, tmp_path)
    s = json.loads((a / "summary.json").read_text())
    s["nees_mean"] = True
    (a / "summary.json").write_text(json.dumps(s))
    # the reader before: float(value), so true read as 1.0
    monkeypatch.setattr(compare, "_figure",
                        lambda run, key, value, scale: None if value is None else float(value) * scale)
    ra, rb = compare.load_run(a), compare.load_run(b)
    table = {"table": {label: {"a": fa, "b": fb, "b_minus_a": d}
                       for label, unit, fa, fb, d in compare.table(ra, rb)}}
    assert table["table"]["NEES mean"]["a"] == 1.0
    assert "not a JSON number" in fuzz_compare.table_wrong(a, b, table)
