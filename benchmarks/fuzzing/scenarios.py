"""Scenario TOML files (`sim.scenario.schema.loads`), in process, on the packaged scenarios.

Two kinds of mutation, each with its oracle (the truth is the TOML text itself, read by the
standard library's `tomllib`):
- equivalent edits that must not matter: a comment line inserted, two adjacent key lines of a
  table swapped, a float written another way (60.0 as 60 or 6.0e1). Accepted: the resolved
  scenario (`to_dict()`) must equal the unmutated file's (else silently_wrong); refused: a
  wrong_refusal.
- value and structure edits (`textmut.mutate_lines`: a value replaced by an extreme, a line
  deleted or duplicated, a truncation, a byte flip) and value edits of the same type (x10, /10,
  negated, +1, a boolean flipped; a vector doubled, zeroed, NaN, 1e300, one element short or
  long). Accepted: every scalar or list that tomllib reads in a
  `[section]` of the mutated text appears unchanged in the resolved scenario (no silent drop or
  coercion of a value the user wrote).
A refusal must be a ScenarioError (an InputError) with one line.
"""

from __future__ import annotations

import math
import tomllib

from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines, split_key_value, what_changed
from ephemeris.errors import InputError
from sim.scenario import schema as scenario


def base_texts() -> list[str]:
    return [scenario.packaged_path(name).read_text(encoding="utf-8")
            for name in scenario.packaged_names()]


def _key_lines(lines):
    """Indices of single-line `key = value` lines inside a plain [section] (not [[...]])."""
    out, section = [], None
    for i, ln in enumerate(lines):
        s = ln.strip()
        if s.startswith("["):
            section = None if s.startswith("[[") else s
        elif section and "=" in s and not s.startswith("#"):
            try:
                tomllib.loads(s)
            except tomllib.TOMLDecodeError:
                continue            # a multi-line value's first line
            out.append(i)
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else
                                                  ("inf" if v > 0 else "-inf"))
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)


def equivalent_edit(text: str, rng) -> str | None:
    lines = text.splitlines()
    keys = _key_lines(lines)
    op = int(rng.integers(3))
    if op == 0:
        lines.insert(int(rng.integers(len(lines) + 1)), "# fuzz: a comment that changes nothing")
        return "\n".join(lines) + "\n"
    if op == 1:
        pairs = [i for i in keys if i + 1 in keys]
        if not pairs:
            return None
        i = pairs[int(rng.integers(len(pairs)))]
        lines[i], lines[i + 1] = lines[i + 1], lines[i]
        return "\n".join(lines) + "\n"
    floats = [i for i in keys if isinstance(next(iter(tomllib.loads(lines[i]).values())), float)]
    if not floats:
        return None
    i = floats[int(rng.integers(len(floats)))]
    key, _, _ = split_key_value(lines[i])
    v = next(iter(tomllib.loads(lines[i]).values()))
    if not math.isfinite(v):
        return None
    lines[i] = f"{key}= {int(v)}" if v.is_integer() and abs(v) < 2**53 else f"{key}= {v:.17e}"
    return "\n".join(lines) + "\n"


def value_edit(text: str, rng) -> str:
    lines = text.splitlines()
    keys = _key_lines(lines)
    if not keys or rng.random() < 0.5:
        return mutate_lines(text, rng)
    i = keys[int(rng.integers(len(keys)))]
    key, _, _ = split_key_value(lines[i])
    v = next(iter(tomllib.loads(lines[i]).values()))
    if isinstance(v, bool):
        new = not v
    elif isinstance(v, (int, float)):
        new = type(v)([v * 10, v / 10 if isinstance(v, float) else v // 10, -v, v + 1, 0][
            int(rng.integers(5))])
    elif isinstance(v, str):
        new = ["x", "", v.upper(), v + " "][int(rng.integers(4))]
    elif isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                           for x in v):
        new = [[x * 2 for x in v], [0.0] * len(v), [float("nan")] * len(v),
               [1e300] * len(v), v[:-1], v + v[-1:]][int(rng.integers(6))]
    else:
        return mutate_lines(text, rng)
    lines[i] = f"{key}= {_toml_value(new)}"
    return "\n".join(lines) + "\n"


def dropped_values(text: str, resolved: dict) -> str:
    """'' when every [section] scalar/list of the text is in the resolved scenario, unchanged."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return "accepted a text that is not TOML"
    for sec, table in data.items():
        if not isinstance(table, dict):
            continue
        for key, value in table.items():
            if isinstance(value, (dict, )) or (isinstance(value, list) and value
                                               and isinstance(value[0], dict)):
                continue
            if sec == "scenario" and key == "extends":
                continue
            got = resolved.get(sec, {}).get(key, "<missing>")
            if not _same(got, value):
                return f"[{sec}] {key} = {value!r} in the file, {got!r} in the resolved scenario"
    return ""


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b or (
        isinstance(a, (int, float)) and isinstance(b, (int, float))
        and not isinstance(a, bool) and not isinstance(b, bool) and a == b)


def fuzz_scenarios(n: int, rng, loads=scenario.loads) -> Tally:
    bases = base_texts()
    refs = [loads(b, source="base.toml").to_dict() for b in bases]
    tally = Tally()
    for i in range(n):
        j = i % len(bases)
        equivalent = i % 3 == 0
        text = equivalent_edit(bases[j], rng) if equivalent else value_edit(bases[j], rng)
        if text is None:
            text, equivalent = value_edit(bases[j], rng), False
        what = f"{scenario.packaged_names()[j]}: {what_changed(bases[j], text)}"
        try:
            got = loads(text, source="fuzz.toml").to_dict()
        except InputError as exc:
            if equivalent:
                tally.add("wrong_refusal", what, str(exc))
            else:
                tally.error(exc, (InputError,), what)
            continue
        except Exception as exc:  # noqa: BLE001
            tally.add("traceback", what, f"{type(exc).__name__}: {exc}")
            continue
        if equivalent:
            why = "" if got == refs[j] else "an edit that changes nothing changed the scenario"
        else:
            why = dropped_values(text, got)
        tally.add("silently_wrong" if why else "ran_ok", what, why)
    return tally
