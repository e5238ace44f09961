"""Each scenario key is declared once (`sim.scenario.key.Key`) and the declaration is complete.

Two properties, each checked on the real declarations and, to show the check can fail, on a
declaration written wrongly on purpose:
- every key has a kind the loader can coerce, a default that its own range and check accept (or
  REQUIRED), a unit (UNITLESS, "-", for a pure number, flag or name) and a meaning; every table
  has a meaning;
- a key's unit is written only in its declaration: no other string literal in sim/scenario/ is
  exactly a declared unit (the old schema passed units to its range checks, `_in(0, 10,
  "m^2/kg")`, and repeated them in a second table of meanings; either would be found).
"""

from __future__ import annotations

import ast
from pathlib import Path

from sim.scenario.coerce import coerce
from sim.scenario.key import REQUIRED, UNITLESS, Key, Section
from sim.scenario.schema import SCHEMA, ScenarioError

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "sim" / "scenario"


def _as_toml(v):
    """A default as the TOML parser would hand it to the loader (lists, not tuples)."""
    return [_as_toml(x) for x in v] if isinstance(v, tuple) else v


def declaration_problems(schema: dict) -> list[str]:
    """What is missing or inconsistent in the declarations of `schema` (section -> Section)."""
    out = []
    for sec, spec in schema.items():
        if not isinstance(spec, Section) or not spec.meaning.strip():
            out.append(f"[{sec}]: no meaning")
        for name, key in spec.items():
            where = f"{sec}.{name}"
            if not isinstance(key, Key):
                out.append(f"{where}: not a Key")
                continue
            if not key.unit.strip():
                out.append(f"{where}: no unit (UNITLESS {UNITLESS!r} for none)")
            if not key.meaning.strip():
                out.append(f"{where}: no meaning")
            if key.default is REQUIRED:
                continue
            try:
                value = coerce(key.kind, _as_toml(key.default), where)
            except (ScenarioError, AssertionError) as exc:
                out.append(f"{where}: default {key.default!r} is not of kind {key.kind!r} ({exc})")
                continue
            if value != key.default:
                out.append(f"{where}: default {key.default!r} coerces to {value!r}")
            elif key.problem(value):
                out.append(f"{where}: default refused: {key.problem(value)}")
    return out


def unit_repeats(source: str, units: set[str]) -> list[str]:
    """Units written in `source` outside a Key's unit slot: a string literal that is exactly a
    declared unit and stands as a call's argument (a check given a unit), a tuple or list element
    or a dict value (a second table of units). Dict keys and subscripts are field names ("day")."""
    tree = ast.parse(source)
    allowed, written = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            args = node.args + [kw.value for kw in node.keywords]
            written += args
            if getattr(node.func, "id", None) == "Key":
                allowed.update(id(kw.value) for kw in node.keywords if kw.arg == "unit")
                if len(node.args) >= 3:
                    allowed.add(id(node.args[2]))
        elif isinstance(node, (ast.Tuple, ast.List)):
            written += node.elts
        elif isinstance(node, ast.Dict):
            written += node.values
    return sorted((n.lineno, n.value) for n in written
                  if isinstance(n, ast.Constant) and isinstance(n.value, str)
                  and n.value in units and id(n) not in allowed)


def _declared_units() -> set[str]:
    return {key.unit for spec in SCHEMA.values() for key in spec.values()} - {UNITLESS}


def test_every_key_has_kind_default_unit_and_meaning():
    assert declaration_problems(SCHEMA) == []


def test_an_incomplete_declaration_is_found():
    broken = {
        "ok": Section("a table", {"a_s": Key(float, 1.0, "s", lo=0, hi=2, meaning="fine")}),
        "bad": Section("", {
            "no_unit": Key(float, 1.0, "", meaning="m"),
            "no_meaning": Key(int, 1, UNITLESS, meaning=" "),
            "out_of_range_s": Key(float, 5.0, "s", lo=0, hi=2, meaning="m"),
            "wrong_kind": Key(int, 1.5, UNITLESS, meaning="m"),
            "unknown_kind": Key("matrix", (), UNITLESS, meaning="m"),
        }),
    }
    problems = declaration_problems(broken)
    assert problems[0] == "[bad]: no meaning"
    assert [p.split(":")[0] for p in problems[1:]] == [
        "bad.no_unit", "bad.no_meaning", "bad.out_of_range_s", "bad.wrong_kind",
        "bad.unknown_kind"]
    assert "must be >= 0 s and <= 2 s" in problems[3]


def test_a_unit_is_written_only_in_its_declaration():
    units = _declared_units()
    assert {"s", "day", "km", "m^2/kg", "us"} <= units       # the scan has units to look for
    found = {path.name: unit_repeats(path.read_text(encoding="utf-8"), units)
             for path in sorted(SCENARIO_DIR.glob("*.py"))}
    assert {name: hits for name, hits in found.items() if hits} == {}


def test_a_unit_written_twice_is_found():
    source = '''
SECTION = {"area_to_mass_m2_kg": Key(float, 0.01, "m^2/kg", lo=0, hi=10, meaning="ratio")}
OLD_STYLE = {"area_to_mass_m2_kg": (float, 0.01, in_range(0, 10, "m^2/kg"))}
MEANINGS = {"truth.area_to_mass_m2_kg": ("m^2/kg", "ratio")}
'''
    assert unit_repeats(source, {"m^2/kg"}) == [(3, "m^2/kg"), (4, "m^2/kg")]


def test_a_range_is_reported_in_the_declared_unit():
    """A value above a key's range is refused naming the key's own unit (none when UNITLESS)."""
    checked = 0
    for spec in SCHEMA.values():
        for key in spec.values():
            if key.hi is None:
                continue
            if key.kind == "vec3":
                too_big = (key.hi * 10 + 1, 0.0, 0.0)
            elif key.kind == "floatlist":
                too_big = (key.hi * 10 + 1,)
            else:
                too_big = key.kind(key.hi * 10 + 1)
            msg = key.problem(too_big)
            assert msg, (key, too_big)
            if key.unit == UNITLESS:
                assert msg.endswith(f"{key.hi:g}"), msg
            else:
                assert msg.endswith(f" {key.unit}"), msg
            checked += 1
    assert checked > 50
