"""Architecture rules of the house (docs/design.md, "Import rules"), read from the source with
`ast` alone: no external tool, nothing imported from the code under test.

Rules: no function in flightnav over 80 lines (a flight-code rule: one screen per function); at
most one broad `except` (bare, `Exception`, `BaseException`) in flightnav, and that one in
flightnav/navigator.py; flightnav imports only the standard library, numpy, scipy.linalg,
ephemeris and itself (filterpy is the tests' reference for its EKF, not a flight dependency),
and no private (`_x`) module or name of another package; nothing
in sim imports hil_stub; no import cycle among the project's modules, counting imports made
inside functions; inside sim, a sub-package imports only those below it (formats < truth <
ground < scenario < analysis < loop < cli), nothing imports sim.cli, and no module sits directly
in sim/ but its __init__. There is no cap on a file's length: a file holds one idea, however long.
The rule checks themselves are exercised on small made-up sources first (`test_detector_*`), so a
rule that passes has been shown able to fail.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flightnav", "ephemeris", "sim", "hil_stub")
MAX_FLIGHT_FUNCTION_LINES = 80
FLIGHT_ALLOWED_ROOTS = {"numpy", "ephemeris", "flightnav"}


# -- reading the source --------------------------------------------------------------------------
def _py_files(package: str) -> list[Path]:
    return sorted(p for p in (ROOT / package).rglob("*.py") if ".venv" not in p.parts)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def imports_of(tree: ast.AST, module: str, is_package: bool) -> list[tuple[str, list[str], int]]:
    """Every import anywhere in the tree (module level and inside functions), as
    (absolute module, imported names, line). Relative imports are resolved against `module`."""
    package = module if is_package else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, [], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            out.append((base, [a.name for a in node.names], node.lineno))
    return out


def broad_handlers(tree: ast.AST) -> list[int]:
    """Lines of `except:`, `except Exception` and `except BaseException` (also inside tuples)."""
    def broad(t):
        if t is None:
            return True
        if isinstance(t, ast.Name):
            return t.id in ("Exception", "BaseException")
        if isinstance(t, ast.Tuple):
            return any(broad(e) for e in t.elts)
        return False
    return [n.lineno for n in ast.walk(tree) if isinstance(n, ast.ExceptHandler) and broad(n.type)]


def long_functions(tree: ast.AST, limit: int) -> list[tuple[str, int, int]]:
    """(name, first line, length) of every function or method longer than `limit` lines."""
    out = []
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = n.end_lineno - n.lineno + 1
            if length > limit:
                out.append((n.name, n.lineno, length))
    return out


def flight_import_problems(imports, where: str) -> list[str]:
    """Imports flight code may not make: a root outside the allowed set (scipy only as
    scipy.linalg; filterpy no longer), or a private module or name of another package."""
    problems = []
    for mod, names, line in imports:
        root = mod.split(".")[0]
        own = root == "flightnav"
        allowed = (root in FLIGHT_ALLOWED_ROOTS or root in sys.stdlib_module_names
                   or mod == "scipy.linalg" or (mod == "scipy" and names == ["linalg"]))
        if not allowed:
            problems.append(f"{where}:{line}: imports {mod} {names or ''}".rstrip())
            continue
        private = [p for p in mod.split(".") + names
                   if p.startswith("_") and not p.startswith("__")]
        if private and not own:
            problems.append(f"{where}:{line}: imports private {mod} {names}")
    return problems


def _import_layers():
    """`tools/import_layers.py` (a script, so loaded from its file): the project's one Tarjan and
    its one statement of sim's layers."""
    import importlib.util

    path = ROOT / "tools" / "import_layers.py"
    spec = importlib.util.spec_from_file_location("import_layers", path)
    layers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(layers)
    return layers


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Components of more than one node, i.e. the import cycles."""
    return _import_layers().cycles({v: set(graph.get(v, ())) for v in graph})


def upward_sim_imports(graph: dict[str, set[str]]) -> list[str]:
    """Imports between sim's sub-packages that run back up, and imports of sim.cli."""
    return _import_layers().upward_imports(graph)


def project_import_graph() -> dict[str, set[str]]:
    """Module -> project modules it imports (anywhere in its file). `from pkg import x` counts
    as an import of pkg.x when that is a module of the project, else of pkg."""
    files = {_module_name(p): p for pkg in PACKAGES for p in _py_files(pkg)}
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        for target, names, _line in imports_of(_parse(path), mod, path.name == "__init__.py"):
            candidates = [f"{target}.{n}" for n in names if f"{target}.{n}" in files]
            if not candidates and target in files:
                candidates = [target]
            graph[mod].update(c for c in candidates if c != mod)
    return graph


# -- the detectors, shown able to fail -----------------------------------------------------------
def test_detector_broad_except_and_long_function():
    tree = ast.parse("def f():\n    try:\n        pass\n    except:\n        pass\n"
                     "    try:\n        pass\n    except (ValueError, Exception):\n        pass\n"
                     "    try:\n        pass\n    except ValueError:\n        pass\n")
    assert broad_handlers(tree) == [4, 8]
    assert long_functions(tree, 12) == [("f", 1, 13)]
    assert long_functions(tree, 13) == []


def test_detector_flight_imports_and_relative_resolution():
    src = ("import numpy as np\nimport scipy.linalg\nfrom scipy import stats\n"
           "from scipy.integrate import _ivp\nimport sim.loop.closed_loop\nfrom . import ekf\n"
           "from ephemeris._private import x\nimport math\nfrom __future__ import annotations\n"
           "import filterpy.kalman\n")
    imps = imports_of(ast.parse(src), "flightnav.navigator", False)
    assert ("flightnav", ["ekf"], 6) in imps
    problems = flight_import_problems(imps, "f.py")
    assert [p.split(":")[1] for p in problems] == ["3", "4", "5", "7", "10"]


def test_detector_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert strongly_connected(graph) == [["a", "b", "c"]]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_detector_sim_layers():
    graph = {"sim.truth.world": {"sim.formats.oem", "sim.scenario.schema"},
             "sim.ground.uplinks": {"sim.truth.world"},
             "sim.loop.closed_loop": {"sim.analysis.summary", "sim.cli.run"},
             "sim.cli.run": {"sim.loop.closed_loop"}, "sim.odd.x": {"sim.truth.world"},
             "hil_stub.cli": {"sim.cli"}, "sim.cli": {"sim.cli.run"}}
    found = upward_sim_imports(graph)
    assert any(f.startswith("sim.truth.world imports sim.scenario.schema") for f in found)
    assert any(f.startswith("sim.loop.closed_loop imports sim.cli.run") for f in found)
    assert any(f.startswith("sim.odd.x imports") for f in found)
    assert any(f.startswith("hil_stub.cli imports sim.cli") for f in found)
    assert len(found) == 4, found                       # the downward ones are allowed


DAY_CONSTANT_HOMES = {("ephemeris/constants.py", "DAY_S"),
                      # integer seconds per day for exact integer MJD arithmetic
                      ("sim/truth/pint_phase.py", "DAY_S_INT")}
CYCLE_CONVERSION_HOME = "flightnav/cycle_grid.py"


def day_constants(tree: ast.AST) -> list[tuple[str, int]]:
    """(name, line) of module-level names bound to the number of seconds in a day."""
    out = []
    for n in getattr(tree, "body", []):
        if isinstance(n, (ast.Assign, ast.AnnAssign)) and isinstance(n.value, ast.Constant) \
                and not isinstance(n.value.value, bool) and n.value.value in (86400, 86400.0):
            targets = n.targets if isinstance(n, ast.Assign) else [n.target]
            out += [(t.id, n.lineno) for t in targets if isinstance(t, ast.Name)]
    return out


def hand_cycle_conversions(tree: ast.AST) -> list[int]:
    """Lines rounding (round, floor) a quotient by a `cycle_s`: a duration or epoch turned into
    cycles by hand instead of through flightnav/cycle_grid.py."""
    def by_cycle(node):
        return any(isinstance(d, ast.BinOp) and isinstance(d.op, ast.Div)
                   and ((isinstance(d.right, ast.Name) and d.right.id.endswith("cycle_s"))
                        or (isinstance(d.right, ast.Attribute) and d.right.attr.endswith("cycle_s")))
                   for d in ast.walk(node))
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Call):
            f = n.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if name in ("round", "floor", "rint") and any(by_cycle(a) for a in n.args):
                out.append(n.lineno)
    return out


def test_detector_day_constants_and_cycle_conversions():
    tree = ast.parse("DAY = 86_400.0\nX = 86400\nY = 3600.0\nflag = True\n"
                     "def f(d, cycle_s, g):\n"
                     "    a = int(round(d * DAY / cycle_s))\n"
                     "    b = int(np.floor(d / g.cycle_s + 1e-9))\n"
                     "    c = int(math.ceil(d / cycle_s - 1e-9))\n"
                     "    return round(d / 7.0)\n")
    assert day_constants(tree) == [("DAY", 1), ("X", 2)]
    assert hand_cycle_conversions(tree) == [6, 7]


# -- the rules -----------------------------------------------------------------------------------
def test_one_day_constant_and_one_cycle_conversion():
    copies, by_hand = [], []
    for pkg in PACKAGES:
        for p in _py_files(pkg):
            rel = str(p.relative_to(ROOT))
            tree = _parse(p)
            copies += [f"{rel}:{line} {name}" for name, line in day_constants(tree)
                       if (rel, name) not in DAY_CONSTANT_HOMES]
            if rel != CYCLE_CONVERSION_HOME:
                by_hand += [f"{rel}:{line}" for line in hand_cycle_conversions(tree)]
    assert not copies, "seconds-per-day constants outside ephemeris.constants:\n" + "\n".join(copies)
    assert not by_hand, "day/epoch -> cycle by hand (use flightnav.cycle_grid):\n" + "\n".join(by_hand)


def test_sim_sub_packages_import_only_downward():
    graph = project_import_graph()
    found = upward_sim_imports(graph)
    assert not found, "imports that run back up inside sim:\n" + "\n".join(found)


def test_no_module_directly_in_sim_but_its_init():
    loose = sorted(p.name for p in (ROOT / "sim").glob("*.py") if p.name != "__init__.py")
    assert not loose, f"modules directly in sim/ (belong in a sub-package): {loose}"
    # sim/__init__ imports nothing: a re-export there would let a low layer reach a high one
    # through `from sim import x` without an arrow between sub-packages
    init_imports = imports_of(_parse(ROOT / "sim" / "__init__.py"), "sim", True)
    assert not init_imports, f"sim/__init__.py imports {init_imports}"
    subs = {p.parent.name for p in (ROOT / "sim").glob("*/__init__.py")}
    layers = set(_import_layers().SIM_LAYERS)
    assert subs == layers, f"sim sub-packages {sorted(subs)} != SIM_LAYERS {sorted(layers)}"


def test_no_flight_function_over_80_lines():
    long = [f"{p.relative_to(ROOT)}:{line} {name}: {n} lines" for p in _py_files("flightnav")
            for name, line, n in long_functions(_parse(p), MAX_FLIGHT_FUNCTION_LINES)]
    assert not long, "flightnav functions over 80 lines:\n" + "\n".join(long)


def test_one_broad_except_in_flight_code_at_the_executive():
    found = [f"{p.relative_to(ROOT)}:{line}" for p in _py_files("flightnav")
             for line in broad_handlers(_parse(p))]
    assert len(found) <= 1, "broad except clauses in flightnav:\n" + "\n".join(found)
    assert all(f.startswith("flightnav/navigator.py:") for f in found), found


def test_flight_imports_only_the_allowed_packages():
    problems = []
    for p in _py_files("flightnav"):
        mod = _module_name(p)
        problems += flight_import_problems(imports_of(_parse(p), mod, p.name == "__init__.py"),
                                           str(p.relative_to(ROOT)))
    assert not problems, "flightnav imports outside its rules:\n" + "\n".join(problems)


def test_sim_never_imports_hil_stub():
    found = [f"{p.relative_to(ROOT)}:{line}: {mod}" for p in _py_files("sim")
             for mod, _names, line in imports_of(_parse(p), _module_name(p),
                                                  p.name == "__init__.py")
             if mod.split(".")[0] == "hil_stub"]
    assert not found, "sim imports hil_stub:\n" + "\n".join(found)


def test_no_import_cycle_among_project_modules():
    graph = project_import_graph()
    assert sum(len(v) for v in graph.values()) > 50, "the import graph came out nearly empty"
    cycles = strongly_connected(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)
