"""`xnav compare RUN_A RUN_B --json`, in process (`inproc`), on mutated copies of two run
folders that `xnav run short_consistency --days 0.5` writes (seeds 1 and 2; made once).

Inputs: one of the three files it reads (summary.json, timeline.csv, truth_errors.csv) of A or
B mutated line-wise (`textmut.mutate_lines`) 40 %; a summary figure replaced by another JSON
value (true, null, a string, a list, NaN, 1e400, ...) 25 %; a CSV cell of a column it reads
replaced, or a row given a cell fewer or more 20 %; a file removed or emptied, a folder
replaced by a file or missing, A given twice 15 %.

Oracle of an accepted call (exit 0):
- the table: each figure is the summary's JSON number (the `json` module's reading; a JSON
  boolean, string, list or object is not a number: accepted, silently wrong) times the row's
  scale, None where the summary has none, B - A their difference;
- the columns compare reads (`sim.analysis.compare.load_run`, the plots' data) equal those of
  the same CSVs split by hand per RFC 4180 (`rfc4180_table`; quoted fields, the header's cell
  count in every record) and converted by numpy (`astype(float64)`): t_days, |sigma_r|, the
  NIS of the rows whose meas_reason is 'accepted', |err_r|; a CSV that is not a table by RFC
  4180 (a record a cell short or more) accepted is silently wrong. (numpy's genfromtxt knows no
  quoting and trips on columns compare does not read, so it is not the splitter.)
A refusal: exit 2, one `error:` line naming the folder (or file) changed.
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np

from benchmarks.fuzzing.inproc import judge_exit, run_xnav
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines, what_changed

FILES = ("summary.json", "timeline.csv", "truth_errors.csv")
SUMMARY_KEYS = ("days", "seed", "measurements_accepted", "pos_err_rms_km",
                "pos_err_rms_after_days", "pos_err_max_km", "vel_err_rms_mps",
                "clock_err_rms_us", "nees_mean", "nis_mean")
JSON_VALUES = ["true", "false", "null", "\"3.5\"", "\"x\"", "[1]", "{\"a\": 1}", "NaN",
               "Infinity", "1e400", "-0.0", "0", "1e308", "\"1_000\"", "\"nan\""]
CELL_VALUES = ["nan", "", "x", "1e400", "inf", "-inf", "1_000", " 1", "0x10", "accepted",
               "\"1,2\""]
READ_COLUMNS = {"timeline.csv": ("t_days", "sigma_r_x_m", "sigma_r_y_m", "sigma_r_z_m",
                                 "meas_reason", "meas_nis"),
                "truth_errors.csv": ("err_r_x_m", "err_r_y_m", "err_r_z_m")}
SCALES = {"vel_err_rms_mps": 1e3}


def base_runs(workdir: Path, timeout_s: float) -> list[Path]:
    out = []
    for seed in (1, 2):
        d = workdir / f"base_run{seed}"
        if not (d / "summary.json").is_file():
            rc, _, err, exc = run_xnav(["run", "short_consistency", "--days", "0.5", "--seed",
                                        str(seed), "--out", str(d), "--no-plots", "--quiet"],
                                       max(timeout_s, 300.0))
            if rc != 0:
                raise RuntimeError(f"the base run failed: {exc} {err[-300:]}")
        out.append(d)
    return out


def _edit_cell(text: str, rng) -> tuple[str, str]:
    lines = text.splitlines()
    header = lines[0].split(",")
    i = int(rng.integers(1, len(lines)))
    cells = lines[i].split(",")
    op = int(rng.integers(4))
    if op == 0:
        cells = cells[:-1]
        what = f"row {i} a cell short"
    elif op == 1:
        cells = cells + ["0"]
        what = f"row {i} a cell more"
    else:
        names = [c for c in header if c in sum(READ_COLUMNS.values(), ())] or header
        col = header.index(names[int(rng.integers(len(names)))])
        value = CELL_VALUES[int(rng.integers(len(CELL_VALUES)))]
        cells[col] = value
        what = f"row {i} {header[col]} = {value!r}"
    lines[i] = ",".join(cells)
    return "\n".join(lines) + "\n", what


def make_case(rng, bases, work: Path, k: int):
    """(run A, run B, description, names a refusal should name)."""
    runs = []
    for j, b in enumerate(bases):
        d = work / f"run{'AB'[j]}"
        if d.is_file() or d.is_symlink():
            d.unlink()
        elif d.exists():
            shutil.rmtree(d)
        shutil.copytree(b, d)
        runs.append(d)
    j = int(rng.integers(2))
    d = runs[j]
    r = rng.random()
    name = FILES[int(rng.integers(len(FILES)))]
    path = d / name
    if r < 0.40:
        text = path.read_text()
        new = mutate_lines(text, rng)
        path.write_text(new, errors="replace")
        return runs[0], runs[1], f"{'AB'[j]}/{name} {what_changed(text, new)}", [d]
    if r < 0.65:
        s = (d / "summary.json").read_text()
        key = SUMMARY_KEYS[int(rng.integers(len(SUMMARY_KEYS)))]
        value = JSON_VALUES[int(rng.integers(len(JSON_VALUES)))]
        obj = json.loads(s)
        obj[key] = "\0"
        text = json.dumps(obj).replace('"\\u0000"', value)
        (d / "summary.json").write_text(text)
        return runs[0], runs[1], f"{'AB'[j]}/summary.json {key} = {value}", [d]
    if r < 0.85:
        name = ("timeline.csv", "truth_errors.csv")[int(rng.integers(2))]
        text, what = _edit_cell((d / name).read_text(), rng)
        (d / name).write_text(text)
        return runs[0], runs[1], f"{'AB'[j]}/{name} {what}", [d]
    op = int(rng.integers(5))
    if op == 0:
        path.unlink()
        what = f"{'AB'[j]}/{name} removed"
    elif op == 1:
        path.write_text("")
        what = f"{'AB'[j]}/{name} emptied"
    elif op == 2:
        shutil.rmtree(d)
        d.write_text("not a folder\n")
        what = f"{'AB'[j]} a file"
    elif op == 3:
        shutil.rmtree(d)
        what = f"{'AB'[j]} missing"
    else:
        return runs[0], runs[0], "A given twice", []
    return runs[0], runs[1], what, [d]


def _number(v):
    """The JSON number v as a float, None for none; raises TypeError for a non-number."""
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"{v!r} is not a JSON number")
    return float(v)


def _same(x, y) -> bool:
    if x is None or y is None:
        return x is None and y is None
    return bool(np.isnan(x) and np.isnan(y)) or x == y or abs(x - y) <= 1e-12 * abs(y)


def table_wrong(a: Path, b: Path, out: dict) -> str:
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    from sim.analysis.compare import ROWS

    for key, label, scale, _ in ROWS:
        try:
            fa = _number(sa.get(key))
            fb = _number(sb.get(key))
        except TypeError as exc:
            return f"summary {key}: {exc}, accepted"
        fa = None if fa is None else fa * scale
        fb = None if fb is None else fb * scale
        row = out["table"].get(label, {})
        d = None if fa is None or fb is None else fb - fa
        for what, want in (("a", fa), ("b", fb), ("b_minus_a", d)):
            got = row.get(what)
            got = None if got is None else float(got)
            if not _same(got, want):
                return f"{label} {what} {got!r}, the summary gives {want!r}"
    return ""


def rfc4180_table(path: Path) -> dict:
    """{column: [cell, ...]} of a CSV split by hand per RFC 4180 (comma-separated fields, a
    field in double quotes may hold commas, line breaks and "" for a quote; blank lines hold no
    record); ValueError on a record whose cell count is not the header's."""
    text = Path(path).read_text()
    records, fields, cell, quoted, i = [], [], [], False, 0
    while i < len(text):
        ch = text[i]
        if quoted:
            if ch == '"' and text[i + 1:i + 2] == '"':
                cell.append('"')
                i += 1
            elif ch == '"':
                quoted = False
            else:
                cell.append(ch)
        elif ch == '"' and not cell:
            quoted = True
        elif ch == ",":
            fields.append("".join(cell))
            cell = []
        elif ch in "\r\n":
            if ch == "\r" and text[i + 1:i + 2] == "\n":
                i += 1
            fields.append("".join(cell))
            records.append(fields)
            fields, cell = [], []
        else:
            cell.append(ch)
        i += 1
    if cell or fields:
        fields.append("".join(cell))
        records.append(fields)
    records = [r for r in records if r != [""]]
    if not records:
        raise ValueError("no header")
    header = records[0]
    for n, r in enumerate(records[1:], start=2):
        if len(r) != len(header):
            raise ValueError(f"record {n}: {len(r)} cells, the header {len(header)}")
    return {name: [r[j] for r in records[1:]] for j, name in reversed(list(enumerate(header)))}


def columns_wrong(folder: Path) -> str:
    from sim.analysis.compare import load_run

    run = load_run(folder)
    try:
        tl = rfc4180_table(folder / "timeline.csv")
        te = rfc4180_table(folder / "truth_errors.csv") \
            if (folder / "truth_errors.csv").is_file() else None
    except ValueError as exc:
        return f"{folder.name}: accepted a CSV that is not a table by RFC 4180: {exc}"

    def num(table, name):
        return np.asarray(table[name], dtype=str).astype(np.float64)

    try:
        t_days = num(tl, "t_days")
        sig = np.linalg.norm(np.array([num(tl, f"sigma_r_{c}_m") for c in "xyz"]), axis=0)
        acc = np.array([x == "accepted" for x in tl["meas_reason"]], bool)
        nis = num(tl, "meas_nis")[acc]
        err = None if te is None else np.linalg.norm(
            np.array([num(te, f"err_r_{c}_m") for c in "xyz"]), axis=0)
    except (ValueError, TypeError, KeyError) as exc:
        return f"{folder.name}: accepted columns numpy cannot read as numbers: {str(exc)[:150]}"
    for name, ours, want in (("t_days", run["t_days"], t_days), ("|sigma_r|", run["sigma_r_m"], sig),
                             ("accepted NIS", run["nis"], nis),
                             ("|err_r|", run.get("pos_err_m"), err)):
        if (ours is None) != (want is None):
            return f"{folder.name}: {name} present {ours is not None}, numpy {want is not None}"
        if ours is not None and not (np.shape(ours) == np.shape(want) and
                                     np.array_equal(ours, want, equal_nan=True)):
            return f"{folder.name}: {name} differs from numpy's reading"
    return ""


def fuzz_compare(n: int, rng, workdir: Path, timeout_s: float = 60.0) -> Tally:
    tally = Tally()
    work = workdir / "compare"
    work.mkdir(exist_ok=True)
    bases = base_runs(work, timeout_s)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for k in range(n):
            a, b, what, names = make_case(rng, bases, work, k)
            rc, stdout, stderr, exc = run_xnav(["compare", str(a), str(b), "--json"], timeout_s)
            verdict = judge_exit(rc, stderr, exc, names, timeout_s)
            if verdict is None:
                try:
                    out = json.loads(stdout.strip().splitlines()[-1])
                    why = table_wrong(a, b, out) or columns_wrong(a) or columns_wrong(b)
                except Exception as exc:  # noqa: BLE001
                    why = f"accepted, and the oracle cannot read the run: {type(exc).__name__}: {exc}"
                verdict = ("silently_wrong", why) if why else ("ran_ok", "")
            tally.add(verdict[0], what, verdict[1])
    return tally
