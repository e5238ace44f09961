"""Coercion of TOML values to the kind a scenario key declares (`sim.scenario.key.Key.kind`).

Each failure raises `ScenarioError` naming the dotted key, the value and what was expected.
"""

from __future__ import annotations

import math

from flightnav.status import CommandKind, names
from sim.scenario.limits import MAX_DV_MPS, PULSAR_NAMES, ScenarioError


def coerce(kind, value, where: str):
    """`value` as `kind` (a `Key.kind`), or ScenarioError naming `where`."""
    def fail(msg):
        raise ScenarioError(f"{where}: {msg}")

    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(f"must be a number, got {type(value).__name__} {value!r}")
        if isinstance(value, int) and (abs(value) > 2**1023 or float(value) != value):
            # TOML integers are exact; past 2^53 float() rounds one (99999999999999999999 to
            # 1e20) and the run would use another value than the file's
            fail(f"the integer {value} has no exact float value (above 2^53); write it as a "
                 "float if that is meant")
        value = float(value)
        if not math.isfinite(value):
            fail(f"must be finite, got {value}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(f"must be an integer, got {type(value).__name__} {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            fail(f"must be true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            fail(f"must be a string, got {type(value).__name__} {value!r}")
        return value
    if not isinstance(value, (list, tuple)):
        fail(f"must be a list, got {type(value).__name__} {value!r}")
    if kind in ("vec3", "floatlist"):
        return tuple(coerce(float, x, where) for x in value)
    if kind == "strlist":
        return tuple(coerce(str, x, where) for x in value)
    if kind == "intlist":
        return tuple(coerce(int, x, where) for x in value)
    if kind == "manoeuvres":
        out = []
        for i, m in enumerate(value):
            w = f"{where}[{i}]"
            if not isinstance(m, dict) or set(m) != {"day", "dv_mps"}:
                raise ScenarioError(f"{w}: each manoeuvre needs exactly the keys day and dv_mps, "
                                    f"got {m!r}")
            day = coerce(float, m["day"], w + ".day")
            dv = coerce("vec3", m["dv_mps"], w + ".dv_mps")
            if day < 0 or len(dv) != 3:
                raise ScenarioError(f"{w}: day must be >= 0 and dv_mps 3 numbers")
            dv_norm = math.sqrt(sum(x * x for x in dv))
            if dv_norm > MAX_DV_MPS:
                raise ScenarioError(f"{w}.dv_mps: |dv| = {dv_norm:.6g} m/s exceeds the limit "
                                    f"{MAX_DV_MPS:g} m/s for one impulsive manoeuvre")
            out.append((day, dv))
        return tuple(out)
    if kind == "commands":

        out = []
        for i, m in enumerate(value):
            w = f"{where}[{i}]"
            if not isinstance(m, dict) or not {"day", "command"} <= set(m) <= {"day", "command",
                                                                              "pulsar"}:
                raise ScenarioError(f"{w}: each command needs the keys day and command (and "
                                    f"optionally pulsar), got {m!r}")
            day = coerce(float, m["day"], w + ".day")
            name = coerce(str, m["command"], w + ".command")
            pulsar = coerce(str, m.get("pulsar", ""), w + ".pulsar")
            if day < 0:
                raise ScenarioError(f"{w}.day: must be >= 0")
            if name not in names(CommandKind).values():
                raise ScenarioError(f"{w}.command: unknown command {name!r}; known: "
                                    f"{', '.join(names(CommandKind).values())}")
            if pulsar and pulsar not in PULSAR_NAMES:
                raise ScenarioError(f"{w}.pulsar: unknown pulsar {pulsar!r}")
            if name == "manoeuvre":
                raise ScenarioError(f"{w}.command: a manoeuvre needs [[uploads.manoeuvres]]")
            out.append((day, name, pulsar))
        return tuple(out)
    if kind == "gaplist":
        gaps = []
        for x in value:
            if not isinstance(x, (list, tuple)):
                fail(f"each gap must be a list [start_day, end_day], got {x!r}")
            if len(x) != 2:
                fail(f"each gap must be [start_day, end_day], got {len(x)} values")
            gaps.append(tuple(coerce(float, y, where) for y in x))
        return tuple(gaps)
    raise AssertionError(kind)


