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

mutmut keeps only the latest result of each mutant, so a run given `--label` is also recorded in
`benchmarks/mutation_record.json` (label, seed, n, date, commit of the suite, each mutant's
result and the diff of each survivor); `--json` prints every recorded run ("recorded", with
the equivalents file applied as it is now) besides what `mutants/` holds for the scope asked.
`--rerun LABEL` runs again the survivors of a recorded run (after new tests, say) and records
them under `--label`. A recorded run says whether tests were written for its survivors before
it was taken (`--chose-tests`): such a sample is no estimate of the whole. `--exclude-seen`
draws the sample from the mutants no recorded run examined (the run records which runs and how
many were left out): its score estimates the mutants nobody looked at or wrote a test for.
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
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flightnav", "ephemeris")
EQUIVALENTS = ROOT / "benchmarks" / "mutation_equivalents.toml"
RECORD = ROOT / "benchmarks" / "mutation_record.json"
KILLED_CODES = {1, 3}
TIMEOUT_CODES = {24, -24, 36, 152, 255}
STATUS = {0: "survived", 5: "no_tests", 33: "no_tests", 34: "skipped", 35: "suspicious",
          37: "type_check"}
SURVIVING = ("survived", "no_tests", "suspicious")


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


def summarise(statuses: dict[str, str], described: dict[str, dict], equivalents: dict,
              coverage: str, in_package: int) -> dict:
    """Counts, score and survivors of {mutant: status}; `described[name]` is describe(name)."""
    counts = {s: 0 for s in ("killed", "timeout", "survived", "no_tests", "suspicious",
                             "skipped", "type_check", "not_checked")}
    survivors, equivalent, stale = [], [], []
    for name in sorted(statuses):
        st = statuses[name]
        counts[st] += 1
        if st not in SURVIVING:
            continue
        info = dict(described[name], status=st)
        claim = equivalents.get(name)
        if claim and claim.get("removed") == info["removed"] and claim.get("added") == info["added"]:
            info["reason"] = claim["reason"]
            equivalent.append(info)
        else:
            if claim:
                stale.append(name)
            survivors.append(info)
    checked = len(statuses) - counts["not_checked"]
    denominator = checked - len(equivalent)
    caught = counts["killed"] + counts["timeout"]
    out = {"mutants_in_package": in_package, "mutants": len(statuses), "checked": checked,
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


def summarise_live(codes: dict, equivalents: dict, chosen: set | None, sampled: bool) -> dict:
    """summarise() of the results in mutants/ (all of a package, or the chosen mutants)."""
    statuses = {n: status_of(codes[n]) for n in sorted(codes) if chosen is None or n in chosen}
    described = {n: describe(n) for n, st in statuses.items() if st in SURVIVING}
    # "full": every mutant of the package has a result; "part": some files or mutants only
    # (the score is theirs); "sample": a uniform random sample (the score is an estimate)
    coverage = ("sample" if sampled else
                "full" if chosen is None and "not_checked" not in statuses.values() else "part")
    return summarise(statuses, described, equivalents, coverage, len(codes))


def same_mutation(recorded: dict, codes: dict) -> str | None:
    """The mutant that now makes the recorded mutation: the same name if its diff is the same,
    else the one of the same function with that diff (an edit of a function renumbers them)."""
    key = (recorded["removed"], recorded["added"])
    name = recorded["mutant"]
    if name in codes and (describe(name)["removed"], describe(name)["added"]) == key:
        return name
    prefix = name.partition("__mutmut_")[0] + "__mutmut_"
    for other in sorted(codes):
        if other.startswith(prefix):
            d = describe(other)
            if (d["removed"], d["added"]) == key:
                return other
    return None


def load_record() -> list[dict]:
    if not RECORD.exists():
        return []
    return json.loads(RECORD.read_text(encoding="utf-8"))["runs"]


def suite_commit() -> str:
    """HEAD, marked when flightnav, ephemeris or tests differ from it (taken just before mutmut
    runs: it copies the tests then)."""
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--", "flightnav", "ephemeris",
                                 "tests"], cwd=ROOT, capture_output=True, text=True).stdout)
    return commit + ("+uncommitted" if dirty else "")


def record_run(label: str, seed, sample, chose_tests: bool, rerun_of, results: dict,
               chosen: set[str], commit: str, started: str,
               excluded: dict | None = None) -> None:
    """Store the chosen mutants' results (and survivors' diffs) under `label` (replacing it)."""
    packages = {}
    for pkg, codes in results.items():
        statuses = {n: status_of(codes[n]) for n in sorted(codes) if n in chosen}
        packages[pkg] = {"mutants_in_package": len(codes), "status": statuses,
                         "described": {n: describe(n) for n, st in statuses.items()
                                       if st in SURVIVING}}
    run = {"label": label, "seed": seed, "sample_per_package": sample,
           "date": started + " to " + time.strftime("%Y-%m-%dT%H:%MZ", time.gmtime()),
           "commit": commit,
           "tests_written_for_this_sample": chose_tests, "rerun_of": rerun_of,
           "packages": packages}
    if excluded is not None:
        # the sample was drawn from the mutants no earlier recorded run had examined
        run["excluded_seen"] = excluded
    runs = [r for r in load_record() if r["label"] != label] + [run]
    RECORD.write_text(json.dumps({"runs": runs}, indent=1, ensure_ascii=False) + "\n",
                      encoding="utf-8")


def summarise_record(run: dict, equivalents: dict) -> dict:
    coverage = "sample" if run["sample_per_package"] and not run["rerun_of"] else "part"
    out = {k: run[k] for k in ("label", "seed", "sample_per_package", "date", "commit",
                               "tests_written_for_this_sample", "rerun_of")}
    if "excluded_seen" in run:
        out["excluded_seen"] = {"runs": run["excluded_seen"]["runs"],
                                "excluded": run["excluded_seen"]["excluded"]}
    out["packages"] = {pkg: summarise(d["status"], d["described"], equivalents, coverage,
                                      d["mutants_in_package"])
                       for pkg, d in run["packages"].items()}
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


def seen_mutants(results: dict, packages) -> tuple[dict[str, set[str]], list[str]]:
    """({package: mutants some recorded run examined}, those runs' labels): every name a run
    gave a result, and each recorded survivor's mutation under its name now (an edit of its
    function renumbers the mutants; a killed one's diff is not recorded, so a killed mutant
    renumbered since is not recognised)."""
    seen = {pkg: set() for pkg in packages}
    labels = []
    for run in load_record():
        labels.append(run["label"])
        for pkg in packages:
            d = run["packages"].get(pkg)
            if not d:
                continue
            seen[pkg].update(n for n in d["status"] if n in results[pkg])
            for info in d["described"].values():
                now = same_mutation(info, results[pkg])
                if now is not None:
                    seen[pkg].add(now)
    return seen, labels


def choose(results: dict, packages, files, sample: int | None, seed: int,
           exclude: dict[str, set[str]] | None = None) -> set[str]:
    chosen = set()
    for pkg in packages:
        names = sorted(set(results[pkg]) - (exclude or {}).get(pkg, set()))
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
    cmd = ["nice", "-n", "15", str(mutmut), "run", "--max-children", "1", *sorted(names)]
    subprocess.run(cmd, cwd=ROOT, check=False, stdout=sys.stderr, stderr=sys.stderr)


def _print_text(title: str, packages: dict) -> None:
    print(title)
    for p, s in packages.items():
        print(f"  {p}: {s['killed'] + s['timeout']} of {s['checked'] - s['equivalent']} caught "
              f"({s['coverage']}), score {s['score']}, interval {s.get('score_interval_95')}, "
              f"{len(s['survivors'])} survivors, {s['equivalent']} equivalent")
        for v in s["survivors"]:
            print(f"    {v['where']}  {v['status']}  - {v['removed']}  + {v['added']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--package", choices=PACKAGES, action="append",
                    help="package(s) to report or run (default: both)")
    ap.add_argument("--files", nargs="+", metavar="GLOB",
                    help="only the mutants of these source files, e.g. flightnav/clock.py")
    ap.add_argument("--run", action="store_true",
                    help="run mutmut on the chosen mutants first (else read mutants/)")
    ap.add_argument("--sample", type=int, help="N random mutants per package")
    ap.add_argument("--seed", type=int, default=1, help="seed of --sample")
    ap.add_argument("--rerun", metavar="LABEL",
                    help="choose the survivors of this recorded run that are not declared "
                         "equivalent (with --run: run them again)")
    ap.add_argument("--mutants", nargs="+", metavar="NAME", default=[],
                    help="these mutants too (mutmut names, as in mutants/ now)")
    ap.add_argument("--generate", action="store_true",
                    help="only let mutmut (re)generate the mutants of changed files, then stop")
    ap.add_argument("--label", help="record the chosen mutants' results under this label")
    ap.add_argument("--exclude-seen", action="store_true",
                    help="with --sample: draw only from the mutants no recorded run examined "
                         "(recorded with the run: which runs, how many left out)")
    ap.add_argument("--chose-tests", action="store_true",
                    help="with --label: tests were written for this sample's survivors")
    args = ap.parse_args(argv)
    os.chdir(ROOT)
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print("benchmarks/mutation.py: mutmut is not installed: pip install -e '.[mutation]'",
              file=sys.stderr)
        return 2
    packages = args.package or list(PACKAGES)
    commit, started = suite_commit(), time.strftime("%Y-%m-%dT%H:%MZ", time.gmtime())
    if args.generate:
        generate()
        return 0
    if args.run:
        generate()      # mutmut regenerates only the files changed since (and first, all)
    results = load_results(packages)
    equivalents = load_equivalents()
    recorded = [summarise_record(r, equivalents) for r in load_record()]
    if not any(results.values()) and not recorded:
        print("benchmarks/mutation.py: no mutmut results in mutants/ and none recorded: "
              "run with --run first", file=sys.stderr)
        return 2
    chosen = None
    excluded = None
    if args.exclude_seen and args.sample is None:
        print("benchmarks/mutation.py: --exclude-seen needs --sample", file=sys.stderr)
        return 2
    if args.rerun:
        runs = {r["label"]: r for r in recorded}
        if args.rerun not in runs:
            print(f"benchmarks/mutation.py: no recorded run {args.rerun!r}", file=sys.stderr)
            return 2
        chosen = set()
        for p in packages:
            # the survivors not declared equivalent (summarise_record applied the file)
            for v in runs[args.rerun]["packages"].get(p, {}).get("survivors", []):
                now = same_mutation(v, results[p])
                if now is None:
                    print(f"benchmarks/mutation.py: {v['mutant']} ({v['where']}) is gone: "
                          "its function no longer has that mutation", file=sys.stderr)
                else:
                    chosen.add(now)
    elif args.files or args.sample is not None:
        exclude = None
        if args.exclude_seen:
            exclude, labels = seen_mutants(results, packages)
            excluded = {"runs": labels, "excluded": {p: len(exclude[p]) for p in packages},
                        "population": {p: len(results[p]) - len(exclude[p]) for p in packages},
                        "names": {p: sorted(exclude[p]) for p in packages}}
        chosen = choose(results, packages, args.files, args.sample, args.seed, exclude)
    if args.mutants:
        unknown = [n for n in args.mutants if not any(n in results[p] for p in packages)]
        if unknown:
            print(f"benchmarks/mutation.py: no such mutant in mutants/: {unknown}",
                  file=sys.stderr)
            return 2
        chosen = (chosen or set()) | set(args.mutants)
    if args.run:
        # mutmut copies the tests into mutants/ as its run starts, after the minutes generate()
        # took: the suite is the one at this moment (the run of 12:29Z recorded HEAD from before
        # generating, older than the tests it ran)
        commit = suite_commit()
        run_mutmut(chosen if chosen is not None else
                   {n for p in packages for n in results[p]})
        results = load_results(packages)
    if args.label:
        if chosen is None:
            print("benchmarks/mutation.py: --label needs --sample, --files, --rerun or --mutants",
                  file=sys.stderr)
            return 2
        record_run(args.label, args.seed if args.sample else None, args.sample,
                   args.chose_tests, args.rerun, results, chosen, commit, started, excluded)
        recorded = [summarise_record(r, equivalents) for r in load_record()]
    current = None
    scoped = chosen is not None or not recorded
    if any(results.values()) and scoped:
        current = {"scope": {"packages": packages, "files": args.files, "rerun": args.rerun,
                             "sample_per_package": args.sample,
                             "seed": args.seed if args.sample else None},
                   "packages": {p: summarise_live(results[p], equivalents, chosen,
                                                  args.sample is not None and not args.rerun)
                                for p in packages}}
    report = {"tool": "mutmut", "tests": "fast tier (-m 'not slow'), pyproject [tool.mutmut]",
              "recorded": recorded, "current": current}
    if args.json:
        print(json.dumps(report, indent=1, ensure_ascii=False))
    else:
        for r in recorded:
            excl = (f", excluding {r['excluded_seen']['excluded']} seen"
                    if "excluded_seen" in r else "")
            _print_text(f"{r['label']} (seed {r['seed']}, n {r['sample_per_package']}, "
                        f"{r['date']}, tests written for it: "
                        f"{r['tests_written_for_this_sample']}{excl})", r["packages"])
        if current:
            _print_text(f"mutants/ now: {current['scope']}", current["packages"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
