"""The project's one exception tree (ephemeris/errors.py) and what `xnav` does with it.

(a) Every exception class defined in flightnav, ephemeris, sim and hil_stub (found with `ast` in
    module and class bodies, then imported) derives from XnavError; the detector is first shown
    to catch a made-up class outside the tree.
(b) A bad input (a missing scenario file, a bad flag value, a malformed .par file) is one line on
    stderr and exit 2, without a traceback.
(c) A programming error inside a command (a plain ValueError or KeyError raised deep in `xnav
    run` or `xnav par check`) is not turned into that one line: it propagates with its
    traceback (exit 1 from the installed command).
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from ephemeris.errors import DataError, InputError, RunError, SolveError, XnavError
from sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flightnav", "ephemeris", "sim", "hil_stub")
MALFORMED_PAR = "PSR J0000+0000\nF0 not-a-number\n"


# -- (a) the detector -----------------------------------------------------------------------------
def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _class_paths(body, prefix=()):
    """Qualified names of the classes in a module or class body (and the classes inside them).
    Classes defined inside functions cannot be imported by name and are not visited."""
    for node in body:
        if isinstance(node, ast.ClassDef):
            yield prefix + (node.name,)
            yield from _class_paths(node.body, prefix + (node.name,))


def exceptions_outside_tree(root: Path, packages) -> list[str]:
    """'module.Class' of every exception class defined in `packages` (under `root`) that does not
    derive from XnavError. Modules are imported only if they define a class."""
    found = []
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            names = list(_class_paths(tree.body))
            if not names:
                continue
            module = importlib.import_module(_module_name(root, path))
            for qual in names:
                obj = module
                for part in qual:
                    obj = getattr(obj, part)
                if issubclass(obj, BaseException) and not issubclass(obj, XnavError):
                    found.append(f"{module.__name__}.{'.'.join(qual)}")
    return found


def test_detector_finds_a_made_up_exception_outside_the_tree(tmp_path, monkeypatch):
    pkg = tmp_path / "madeup_errors_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "bad.py").write_text(
        "from ephemeris.errors import InputError\n"
        "class MadeUpError(ValueError):\n    pass\n"
        "class InTree(InputError):\n    pass\n"
        "class NotAnException:\n"
        "    class NestedError(RuntimeError):\n        pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert exceptions_outside_tree(tmp_path, ("madeup_errors_pkg",)) == [
        "madeup_errors_pkg.bad.MadeUpError", "madeup_errors_pkg.bad.NotAnException.NestedError"]


def test_every_exception_class_of_the_project_derives_from_xnav_error():
    assert exceptions_outside_tree(ROOT, PACKAGES) == []


def test_the_classes_keep_the_standard_bases_their_callers_catch():
    """The tree was added without changing what `except ValueError` etc. catch."""
    from ephemeris.onboard import OnboardEphemerisFileMissing
    from ephemeris.planets import EphemerisDataMissing
    from ephemeris.pulsars import get_pulsar
    from ephemeris.timescales import TimeRangeError
    from hil_stub.harness import HilError
    from sim.scenario.limits import ScenarioError
    from sim.truth.cruise_design import TrajectoryDesignError
    from sim.truth.lambert import LambertError

    assert issubclass(ScenarioError, InputError) and issubclass(ScenarioError, ValueError)
    assert issubclass(EphemerisDataMissing, DataError)
    assert issubclass(EphemerisDataMissing, FileNotFoundError)
    assert issubclass(OnboardEphemerisFileMissing, DataError)
    assert issubclass(OnboardEphemerisFileMissing, ValueError)
    assert issubclass(OnboardEphemerisFileMissing, FileNotFoundError)
    assert issubclass(TimeRangeError, DataError) and issubclass(TimeRangeError, ValueError)
    assert issubclass(LambertError, SolveError) and issubclass(LambertError, ValueError)
    assert issubclass(TrajectoryDesignError, SolveError)
    assert issubclass(TrajectoryDesignError, RuntimeError)
    assert issubclass(HilError, RunError) and issubclass(HilError, RuntimeError)
    with pytest.raises(KeyError) as caught:            # callers look pulsar names up
        get_pulsar("NOPE")
    assert isinstance(caught.value, InputError)
    assert str(caught.value).startswith("unknown pulsar 'NOPE'")   # the message, not its repr


# -- (b) bad input: one line, exit 2 ----------------------------------------------------------------
def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_installed_command_missing_scenario_file_exits_2_with_one_line(tmp_path):
    """Through the interpreter as the `xnav` script runs it (sys.exit(main())), not capsys."""
    missing = tmp_path / "no_such_scenario.toml"
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from sim.cli import main; sys.exit(main())",
         "run", str(missing), "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    line = _one_line(proc.stderr)
    assert line.startswith("xnav run: error: ") and "no_such_scenario.toml" in line


def test_bad_flag_value_is_one_line_naming_the_flag(capsys):
    assert main(["toa", "--pulsar", "B1937+21", "--tobs", "-5", "--trials", "2"]) == 2
    assert "--tobs" in _one_line(capsys.readouterr().err)


def test_malformed_par_file_is_one_line_naming_file_line_and_field(tmp_path, capsys):
    par = tmp_path / "malformed.par"
    par.write_text(MALFORMED_PAR)
    assert main(["par", "convert", str(par), "--out", str(tmp_path / "out.par")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "malformed.par, line 2" in line and "F0" in line


def test_argparse_errors_and_interrupts_keep_their_exits(monkeypatch, capsys):
    with pytest.raises(SystemExit) as caught:        # argparse's own usage error
        main(["run", "--days", "not-a-number"])
    assert caught.value.code == 2

    def interrupted(args):
        raise KeyboardInterrupt

    import sim.cli.catalog

    monkeypatch.setattr(sim.cli.catalog, "run", interrupted)
    assert main(["catalog"]) == 130
    assert "interrupted" in capsys.readouterr().err


# -- (c) programming errors keep their traceback ------------------------------------------------
def test_plain_value_error_deep_in_run_propagates(tmp_path, monkeypatch):
    """A numpy-style ValueError three calls below the command (run -> simulate -> flight_load)
    is a fault of the program, not one line and exit 2."""
    import sim.ground.flight_load

    def broken_load_document(*args, **kwargs):
        raise ValueError("operands could not be broadcast together with shapes (3,) (4,)")

    monkeypatch.setattr(sim.ground.flight_load, "load_document", broken_load_document)
    with pytest.raises(ValueError, match="broadcast") as caught:
        main(["run", "short_consistency", "--days", "0.5", "--quiet", "--no-plots",
              "--out", str(tmp_path / "out")])
    assert not isinstance(caught.value, XnavError)
    assert "flight_load" in [entry.name for entry in caught.traceback]


def test_plain_key_error_in_par_check_propagates(tmp_path, monkeypatch):
    import ephemeris.par_keys

    par = tmp_path / "fine.par"
    par.write_text("PSR J0000+0000\nF0 100.0\n")

    def broken_survey(text):
        return {}["no such key"]

    monkeypatch.setattr(ephemeris.par_keys, "survey", broken_survey)
    with pytest.raises(KeyError, match="no such key") as caught:
        main(["par", "check", str(par)])
    assert "broken_survey" in [entry.name for entry in caught.traceback]


def test_installed_command_shows_a_programming_error_with_traceback_and_exit_1(tmp_path):
    par = tmp_path / "fine.par"
    par.write_text("PSR J0000+0000\nF0 100.0\n")
    script = ("import sys, ephemeris.par_keys as pk\n"
              "def broken_survey(text):\n    return {}['no such key']\n"
              "pk.survey = broken_survey\n"
              "from sim.cli import main\nsys.exit(main())\n")
    proc = subprocess.run([sys.executable, "-c", script, "par", "check", str(par)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "Traceback (most recent call last)" in proc.stderr
    assert "KeyError: 'no such key'" in proc.stderr and "broken_survey" in proc.stderr


@pytest.mark.parametrize("error", ["SolveError", "RunError", "XnavError"])
def test_project_errors_that_are_not_the_users_keep_their_traceback(monkeypatch, error):
    """Only InputError and DataError become one line: a failed solve, a failed run or a bare
    XnavError raised by a command propagates (exit 1 with its traceback)."""
    import ephemeris.errors
    import sim.cli.catalog

    cls = getattr(ephemeris.errors, error)

    def failing(args):
        raise cls("the design found no transfer")

    monkeypatch.setattr(sim.cli.catalog, "run", failing)
    with pytest.raises(cls, match="no transfer"):
        main(["catalog"])
