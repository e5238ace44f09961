"""Import layers of the repository: module graph from the source (ast), cycles and upward imports.

    python tools/import_layers.py        prints the problems, exit status 1 if any

Every import counts, also those inside functions (a lazy import is still a dependency). Checks:
no cycle between modules (a module importing one that imports it, directly or through others);
`sim` never imports `hil_stub`; `flightnav` imports neither `sim` nor `hil_stub`; the HIL flight
host (`hil_stub.fsw_host`) imports only `flightnav`, `ephemeris` and `hil_stub`; inside `sim`, a
sub-package imports only those below it in `SIM_LAYERS` (and nothing imports `sim.cli`).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sim", "hil_stub", "flightnav", "ephemeris")
FORBIDDEN = {"sim": ("hil_stub",), "flightnav": ("sim", "hil_stub"),
             "ephemeris": ("sim", "hil_stub", "flightnav")}
HOST_ALLOWED = ("flightnav", "ephemeris", "hil_stub")
# sim's sub-packages, lowest first: each may import only those before it (docs/design.md).
SIM_LAYERS = ("formats", "truth", "ground", "scenario", "analysis", "loop", "cli")


def modules(root: Path = ROOT) -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """Repository modules `name` imports (`from a import b` counts a.b when that is a module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_pkg else name.split(".")[:-1]
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def graph(root: Path = ROOT) -> dict[str, set[str]]:
    mods = modules(root)
    known = set(mods)
    return {m: imports_of(m, p, known) for m, p in mods.items()}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def problems(root: Path = ROOT) -> list[str]:
    g = graph(root)
    # a package's __init__ importing its own modules is not a cycle of ideas: leave those edges out
    g = {m: {t for t in ts if not (m in PACKAGES or m == "sim.cli") or not t.startswith(m + ".")}
         for m, ts in g.items()}
    out = [f"import cycle: {' <-> '.join(c)}" for c in cycles(g)]
    for m, ts in sorted(g.items()):
        top = m.split(".")[0]
        for t in sorted(ts):
            if t.split(".")[0] in FORBIDDEN.get(top, ()):
                out.append(f"{m} imports {t} ({top} must not import {t.split('.')[0]})")
    out += upward_imports(g)
    for t in sorted(reachable(g, "hil_stub.fsw_host")):
        if t.split(".")[0] not in HOST_ALLOWED:
            out.append(f"hil_stub.fsw_host reaches {t} (the flight host imports only "
                       f"{', '.join(HOST_ALLOWED)})")
    return out


def sim_layer(module: str) -> str | None:
    """The sim sub-package a module belongs to (None outside sim or for sim/__init__)."""
    parts = module.split(".")
    return parts[1] if parts[0] == "sim" and len(parts) > 1 else None


def upward_imports(g: dict[str, set[str]], layers=SIM_LAYERS) -> list[str]:
    """Imports between sim's sub-packages that run back up (or sideways into an unknown one), and
    any import of sim.cli from outside it."""
    out = []
    for m, ts in sorted(g.items()):
        here = sim_layer(m)
        for t in sorted(ts):
            there = sim_layer(t)
            if there == "cli" and here != "cli":
                out.append(f"{m} imports {t} (nothing imports sim.cli)")
            elif here is None or there is None or here == there:
                continue
            elif here not in layers or there not in layers:
                out.append(f"{m} imports {t} (sub-package not in SIM_LAYERS)")
            elif layers.index(there) > layers.index(here):
                out.append(f"{m} imports {t} (sim.{here} sits below sim.{there})")
    return out


def reachable(g: dict[str, set[str]], start: str) -> set[str]:
    """Modules `start` imports directly or through others."""
    seen, todo = set(), [start]
    while todo:
        for t in g.get(todo.pop(), ()):
            if t not in seen:
                seen.add(t)
                todo.append(t)
    return seen


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else ROOT
    found = problems(root)
    for p in found:
        print(p)
    print(f"{len(found)} problem(s) in {len(modules(root))} modules")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
