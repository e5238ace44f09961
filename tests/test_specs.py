"""The run's specs: the truth and the ground are built from their own specs, never from the
Scenario, and their modules do not import the layers above them."""

import ast
from pathlib import Path

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.cycle_grid import cycle_at_s, whole_cycles
from sim.ground.spec import GroundSpec
from sim.loop import closed_loop
from sim.scenario import schema
from sim.scenario.schema import Scenario
from sim.truth.spec import TruthSpec, truth_margin_s

ROOT = Path(__file__).resolve().parents[1]
# package -> the packages it must not import (those above it; the truth is below the ground)
FORBIDDEN = {
    "sim.truth": ("sim.ground", "sim.scenario", "sim.analysis", "sim.loop", "sim.cli"),
    "sim.ground": ("sim.scenario", "sim.analysis", "sim.loop", "sim.cli"),
}


def imports_running_up(source: str, package: str) -> list[str]:
    """The modules `source` (a module of `package`) imports, anywhere in it, that the rule
    forbids."""
    bad = FORBIDDEN[package]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found += [n for n in names if any(n == b or n.startswith(b + ".") for b in bad)]
    return found


def test_the_rule_catches_an_import_that_runs_up():
    """Shown able to fail: made-up sources with an import at the top and one in a function."""
    top = "from sim.scenario.schema import Scenario\n"
    inner = "def f():\n    import sim.loop.closed_loop as cl\n    return cl\n"
    assert imports_running_up(top, "sim.truth") == ["sim.scenario.schema"]
    assert imports_running_up(inner, "sim.ground") == ["sim.loop.closed_loop"]
    assert imports_running_up("from sim.ground.spec import GroundSpec\n", "sim.truth") == [
        "sim.ground.spec"]
    assert imports_running_up("from sim.truth.spec import TruthSpec\n", "sim.ground") == []
    assert imports_running_up("from sim.scenarios_data import x\n", "sim.ground") == []


def test_truth_and_ground_modules_import_nothing_above_them():
    for package in FORBIDDEN:
        folder = ROOT.joinpath(*package.split("."))
        for path in sorted(folder.glob("*.py")):
            assert imports_running_up(path.read_text(encoding="utf-8"), package) == [], path


def test_a_run_hands_the_truth_and_the_ground_specs_never_the_scenario(monkeypatch):
    """A real short run with spies on build_world, flight_load and uplink_schedule."""
    seen = []

    def spy(name, real):
        def wrapper(*args, **kwargs):
            seen.append((name, args))
            return real(*args, **kwargs)
        return wrapper

    for name in ("build_world", "flight_load", "uplink_schedule"):
        monkeypatch.setattr(closed_loop, name, spy(name, getattr(closed_loop, name)))
    scn = schema.load("short_consistency").replace(scenario={"days": 1.0})
    res = closed_loop.simulate(scn)
    assert [name for name, _ in seen] == ["build_world", "flight_load", "uplink_schedule"]
    for name, args in seen:
        assert not any(isinstance(a, Scenario) for a in args), name
    assert isinstance(seen[0][1][0], TruthSpec)
    assert isinstance(seen[1][1][0], GroundSpec) and isinstance(seen[2][1][0], GroundSpec)
    assert res.summary["cycles"] == closed_loop.n_cycles_for(scn) > 0


def test_cycle_conversions_keep_the_two_rounding_rules_of_before():
    """cycle_at_s: floor with 1e-9 slack (an epoch on a boundary starts that cycle);
    whole_cycles: nearest. Both bit for bit the formulas they replace."""
    cycle_s = 2500.0
    assert cycle_at_s(2.0 * DAY_S, cycle_s) == 69          # 69.12 cycles: in cycle 69
    assert cycle_at_s(25 * cycle_s * (1 - 1e-12), cycle_s) == 25   # a hair before a boundary
    assert whole_cycles(2.0 * DAY_S, cycle_s) == 69
    assert whole_cycles(1.0 * DAY_S, cycle_s) == 35        # 34.56 rounds up
    # the edges, written out by hand: the slack is 1e-9 of a cycle, no more (5e-8 of a cycle
    # before a boundary is still the cycle before), and a half cycle rounds to even as Python's
    # round() does (the rule the replaced code used), not up
    assert cycle_at_s((25 - 5e-8) * cycle_s, cycle_s) == 24
    assert cycle_at_s(25 * cycle_s * (1 + 1e-12), cycle_s) == 25
    assert whole_cycles(2.5 * cycle_s, cycle_s) == 2
    assert whole_cycles(3.5 * cycle_s, cycle_s) == 4
    assert whole_cycles(2.5000001 * cycle_s, cycle_s) == 3
    rng = np.random.default_rng(0)
    for day in rng.uniform(0, 400, 200):
        for cyc in (2500.0, 600.0, 86.4):
            assert cycle_at_s(day * DAY_S, cyc) == int(np.floor(day * DAY_S / cyc + 1e-9))
            assert whole_cycles(day * DAY_S, cyc) == int(round(day * DAY_S / cyc))


def test_truth_margin_is_two_cycles_and_a_dwell():
    assert truth_margin_s(2500.0, 10_000.0) == 15_000.0
