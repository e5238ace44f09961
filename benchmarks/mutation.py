"""Mutation testing of the core (flightnav, ephemeris) with mutmut: score per package, survivors.

The tool is mutmut 3 (`pip install -e '.[mutation]'`), configured in pyproject.toml
`[tool.mutmut]`: it copies the tree into `mutants/`, maps each test of the fast tier
(`-m "not slow"`) to the functions it runs, and runs only those tests on each mutant.

Without `--run` this reads the results mutmut left in `mutants/` (what was run, nothing more).
`--run` first lets mutmut generate the mutants, then runs the chosen ones at low priority with
one child: all of a package (`--package`), the mutants of some files (`--files`), or a uniform
random sample of `--sample N` per package (`--seed`), whose score is then reported as a sample,
with its 95 % Wilson interval, never as the full score. Figures per package:

- mutants: generated; checked: those with a result; killed (a test failed), timeout (the tests
  ran past mutmut's limit: counted as killed, the run was stopped by the mutation), survived,
  no_tests (no fast test runs the function: a survivor too), suspicious (slower than expected
  but finished), not_checked;
- equivalent: survivors declared equivalent in `benchmarks/mutation_equivalents.toml`, each
  with its reason and the exact lines it changes (a claim whose lines no longer match the mutant
  is reported under stale_equivalents and not honoured);
- score = (killed + timeout) / (checked - equivalent), and survivors with file:line and diff.
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import json
import math
import os
import random
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flightnav", "ephemeris")
EQUIVALENTS = ROOT / "benchmarks" / "mutation_equivalents.toml"
KILLED_CODES = {1, 3}
TIMEOUT_CODES = {24, -24, 36, 152, 255}
STATUS = {0: "survived", 5: "no_tests", 33: "no_tests", 34: "skipped", 35: "suspicious",
          37: "type_check"}


def status_of(code) -> str:
    if code is None:
        return "not_checked"
    if code in KILLED_CODES:
        return "killed"
    if code in TIMEOUT_CODES:
        return "timeout"
    return STATUS.get(code, "suspicious")


def meta_files(package: str):
    return sorted((ROOT / "mutants" / package).rglob("*.py.meta"))


def load_results(packages) -> dict[str, dict[str, object]]:
    """{package: {mutant name: exit code or None}} from mutmut's per-file .meta files."""
    out = {}
    for pkg in packages:
        codes = {}
        for meta in meta_files(pkg):
            codes.update(json.loads(meta.read_text())["exit_code_by_key"])
        out[pkg] = codes
    return out


def source_path(mutant: str) -> Path:
    """flightnav.clock.x_bias_s__mutmut_1 -> flightnav/clock.py"""
    module = mutant.partition("__mutmut_")[0].rpartition(".")[0]
    return Path(*module.split(".")).with_suffix(".py")


def function_name(mutant: str) -> tuple[str | None, str]:
    """(class or None, function) of a mutant's name (mutmut's x_f / xǁClassǁf mangling)."""
    mangled = mutant.partition("__mutmut_")[0].rpartition(".")[2]
    if "ǁ" in mangled:
        _, cls, fn = mangled.split("ǁ")
        return cls, fn
    return None, mangled[2:]


def _def_line(path: Path, cls: str | None, fn: str) -> int:
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    scopes = [tree]
    if cls is not None:
        scopes = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == cls]
    for scope in scopes:
        for node in ast.iter_child_nodes(scope):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == fn:
                return min([node.lineno] + [d.lineno for d in node.decorator_list])
    return 0


def describe(mutant: str) -> dict:
    """file:line of the first changed line, and the removed / added lines of the mutant."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    path = source_path(mutant)
    diff = get_diff_for_mutant(mutant, path=path)
    cls, fn = function_name(mutant)
    removed = [ln[1:].strip() for ln in diff.splitlines()
               if ln.startswith("-") and not ln.startswith("---")]
    added = [ln[1:].strip() for ln in diff.splitlines()
             if ln.startswith("+") and not ln.startswith("+++")]
    line = 0
    m = re.search(r"^@@ -(\d+)", diff, flags=re.M)
    if m:
        offset = int(m.group(1))
        for ln in diff.split("@@", 2)[2].splitlines()[1:]:
            if ln.startswith("-"):
                break
            if not ln.startswith("+"):
                offset += 1
        line = _def_line(path, cls, fn) + offset - 1
    return {"mutant": mutant, "where": f"{path}:{line}", "removed": removed, "added": added}


def load_equivalents() -> dict[str, dict]:
    if not EQUIVALENTS.exists():
        return {}
    data = tomllib.loads(EQUIVALENTS.read_text(encoding="utf-8"))
    return {e["mutant"]: e for e in data.get("equivalent", [])}


def wilson_95(k: int, n: int) -> list[float] | None:
    if n == 0:
        return None
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [round(centre - half, 4), round(centre + half, 4)]


def summarise(pkg: str, codes: dict, equivalents: dict, chosen: set | None,
              sampled: bool) -> dict:
    counts = {s: 0 for s in ("killed", "timeout", "survived", "no_tests", "suspicious",
                             "skipped", "type_check", "not_checked")}
    survivors, equivalent, stale = [], [], []
    in_scope = [n for n in sorted(codes) if chosen is None or n in chosen]
    for name in in_scope:
        st = status_of(codes[name])
        counts[st] += 1
        if st not in ("survived", "no_tests", "suspicious"):
            continue
        info = describe(name)
        info["status"] = st
        claim = equivalents.get(name)
        if claim and claim.get("removed") == info["removed"] and claim.get("added") == info["added"]:
            info["reason"] = claim["reason"]
            equivalent.append(info)
        else:
            if claim:
                stale.append(name)
            survivors.append(info)
    checked = len(in_scope) - counts["not_checked"]
    denominator = checked - len(equivalent)
    caught = counts["killed"] + counts["timeout"]
    # "full": every mutant of the package has a result; "part": some files or mutants only
    # (the score is theirs); "sample": a uniform random sample (the score is an estimate)
    coverage = ("sample" if sampled else
                "full" if chosen is None and counts["not_checked"] == 0 else "part")
    out = {"mutants_in_package": len(codes), "mutants": len(in_scope), "checked": checked,
           **counts, "equivalent": len(equivalent),
           "score": round(caught / denominator, 4) if denominator else None,
           "coverage": coverage}
    if coverage != "full":
        out["score_interval_95"] = wilson_95(caught, denominator)
    out["survivors"] = survivors
    out["equivalents"] = equivalent
    if stale:
        out["stale_equivalents"] = stale
    return out


def generate() -> None:
    """Let mutmut copy the tree and write every mutant (no tests run)."""
    code = ("import os; from mutmut.__main__ import set_mutant_under_test, "
            "store_lines_covered_by_tests, create_mutants;"
            "from mutmut.utils.file_utils import copy_src_dir, copy_also_copy_files;"
            "set_mutant_under_test('mutant_generation'); os.makedirs('mutants', exist_ok=True);"
            "copy_src_dir(); copy_also_copy_files(); store_lines_covered_by_tests();"
            "print(create_mutants(1))")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, stdout=sys.stderr)


def choose(results: dict, packages, files, sample: int | None, seed: int) -> set[str]:
    chosen = set()
    for pkg in packages:
        names = sorted(results[pkg])
        if files:
            names = [n for n in names
                     if any(fnmatch.fnmatch(str(source_path(n)), f) for f in files)]
        if sample is not None and sample < len(names):
            names = random.Random(f"{seed}:{pkg}").sample(names, sample)
        chosen.update(names)
    return chosen


def run_mutmut(names: set[str]) -> None:
    """mutmut on the chosen mutants, niced, one child (the machine is shared)."""
    mutmut = Path(sys.executable).with_name("mutmut")
    cmd = ["nice", "-n", "10", str(mutmut), "run", "--max-children", "1", *sorted(names)]
    subprocess.run(cmd, cwd=ROOT, check=False, stdout=sys.stderr, stderr=sys.stderr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--package", choices=PACKAGES, action="append",
                    help="package(s) to report or run (default: both)")
    ap.add_argument("--files", nargs="+", metavar="GLOB",
                    help="only the mutants of these source files, e.g. flightnav/clock.py")
    ap.add_argument("--run", action="store_true",
                    help="run mutmut on the chosen mutants first (else read mutants/)")
    ap.add_argument("--sample", type=int, help="with --run: N random mutants per package")
    ap.add_argument("--seed", type=int, default=1, help="seed of --sample")
    args = ap.parse_args(argv)
    os.chdir(ROOT)
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print("benchmarks/mutation.py: mutmut is not installed: pip install -e '.[mutation]'",
              file=sys.stderr)
        return 2
    packages = args.package or list(PACKAGES)
    if args.run and not all(meta_files(p) for p in packages):
        generate()
    results = load_results(packages)
    if not any(results.values()):
        print("benchmarks/mutation.py: no mutmut results in mutants/: run with --run first",
              file=sys.stderr)
        return 2
    chosen = None
    if args.files or args.sample is not None:
        chosen = choose(results, packages, args.files, args.sample, args.seed)
    if args.run:
        run_mutmut(chosen if chosen is not None else
                   {n for p in packages for n in results[p]})
        results = load_results(packages)
    equivalents = load_equivalents()
    report = {"tool": "mutmut", "tests": "fast tier (-m 'not slow'), pyproject [tool.mutmut]",
              "scope": {"packages": packages, "files": args.files, "sample_per_package":
                        args.sample, "seed": args.seed if args.sample else None},
              "packages": {p: summarise(p, results[p], equivalents, chosen, args.sample is not None)
                           for p in packages}}
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        for p, s in report["packages"].items():
            print(f"{p}: {s['checked']} of {s['mutants']} checked ({s['coverage']}), "
                  f"score {s['score']}, "
                  f"{len(s['survivors'])} survivors, {s['equivalent']} equivalent")
            for v in s["survivors"]:
                print(f"  {v['where']}  {v['status']}  - {v['removed']}  + {v['added']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
