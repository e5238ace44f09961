"""docs/scenarios.md is what `python -m sim.scenario.doc` writes from the key declarations today.

Defaults in the document are the values the loader (`sim.scenario.schema.from_dict`) applies to a file
that leaves a key out, so a documented default that differs from the code's default makes the
regenerated text differ and this test fail. A second, independent reading: each default in the
committed document is parsed back (as TOML) and compared with what the loader applies, and the
committed document is parsed for its keys, which must be exactly the schema's. That every key
declares a unit and a meaning is tests/test_scenario_keys.py's.
Regenerate with: python -m sim.scenario.doc > docs/scenarios.md
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from sim.scenario import doc as scenario_doc
from sim.scenario.schema import SCHEMA

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
ROW = re.compile(r"^\| `(?P<key>[a-z0-9_]+)` \| [^|]+ \| [^|]+ \| (?P<default>[^|]+) \| .+ \|$")


def _documented() -> dict[str, str]:
    """Dotted key -> default cell, read from the committed document."""
    out, section = {}, None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^## \[(\w+)\]$", line)
        if m:
            section = m.group(1)
            continue
        m = ROW.match(line)
        if m and section:
            out[f"{section}.{m.group('key')}"] = m.group("default").strip()
    return out


def test_committed_document_equals_the_generated_one():
    assert DOC.read_text(encoding="utf-8") == scenario_doc.render(), (
        "docs/scenarios.md is out of date: python -m sim.scenario.doc > docs/scenarios.md")


def test_documented_keys_and_defaults_match_the_loader():
    documented = _documented()
    schema_keys = {f"{s}.{k}" for s, spec in SCHEMA.items() for k in spec}
    assert set(documented) == schema_keys
    applied = scenario_doc.applied_defaults()
    for dotted, cell in documented.items():
        if cell == "required":
            assert dotted in scenario_doc.required_keys(), dotted
            continue
        value = tomllib.loads(f"v = {cell.strip('`')}")["v"]
        expected = applied[dotted]
        if isinstance(expected, tuple):
            value = _as_tuple(value)
        assert value == expected, f"{dotted}: documented {cell}, loader applies {expected!r}"


def _as_tuple(v):
    return tuple(_as_tuple(x) for x in v) if isinstance(v, list) else v
