"""Fuzz findings, scenarios (benchmarks/fuzzing/scenarios.py, full run of 5,000 on 2026-12-22):
`[guidance] step_days = 99999999999999999999` (a TOML integer) was read as the float 1e20,
another value than the file's, without a word. A float key given an integer float() cannot
hold exactly (above 2^53) is now refused naming the key.

References: tomllib (the TOML integer is exact) and Python's exact int/float comparison
(float(99999999999999999999) == 1e20 != 99999999999999999999).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from sim.scenario import schema as scenario
from sim.scenario.limits import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "sim/scenarios/static_30au_y.toml").read_text()


def _with_step_days(text: str) -> str:
    lines = [f"step_days = {text}" if ln.split("=")[0].strip() == "step_days" else ln
             for ln in BASE.splitlines()]
    return "\n".join(lines) + "\n"


def test_an_integer_a_float_cannot_hold_is_refused_by_key():
    text = _with_step_days("99999999999999999999")
    value = tomllib.loads(text)["guidance"]["step_days"]
    assert isinstance(value, int) and float(value) != value          # the rounding it was
    with pytest.raises(ScenarioError, match=r"guidance\.step_days") as err:
        scenario.loads(text, source="s.toml")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("text, want", [("30", 30.0), ("9007199254740992", 2.0**53),
                                        ("99999999999999999999.0", 1e20)])
def test_exact_integers_and_floats_are_read_as_written(text, want):
    got = scenario.loads(_with_step_days(text), source="s.toml").to_dict()["guidance"]
    assert got["step_days"] == want
