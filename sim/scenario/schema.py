"""Scenario files: TOML in, a validated, frozen `Scenario` out.

A scenario says everything a closed-loop run needs: the craft's true trajectory, the truth's own
dynamics and faults, the onboard filter's a priori knowledge, the clock, the instrument, the
observation schedule and the ground's upload schedule. Every parameter carries its unit in its
key (`dwell_s`, `area_cm2`, `initial_pos_sigma_km`). Keys not in the schema and values out of range
raise `ScenarioError` naming the file, the key and the reason, so a typo never silently falls back
to a default.

The default scenario, `cruise_to_mars.toml`, ships inside the package (`sim/scenarios/`); the
top-level `scenarios/` folder links to the same files.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import sim.scenario.limits as lim
from ephemeris.constants import DAY_S
from flightnav.cycle_grid import whole_cycles
from sim.scenario.coerce import coerce
from sim.scenario.faults_keys import FAULTS
from sim.scenario.guidance_keys import GUIDANCE
from sim.scenario.instrument_keys import INSTRUMENT
from sim.scenario.key import Section
from sim.scenario.limits import ScenarioError
from sim.scenario.navigator_keys import CLOCK, FILTER, SCHEDULE
from sim.scenario.run_keys import OUTPUT, SCENARIO, TRAJECTORY
from sim.scenario.truth_keys import TRUTH
from sim.scenario.uploads_keys import UPLOADS

DEFAULT_SCENARIO = "cruise_to_mars"

# Section name -> its keys (`sim.scenario.key.Key`); this order is the document's and the errors'.
SCHEMA: dict[str, Section] = {
    "scenario": SCENARIO,
    "trajectory": TRAJECTORY,
    "truth": TRUTH,
    "filter": FILTER,
    "clock": CLOCK,
    "instrument": INSTRUMENT,
    "schedule": SCHEDULE,
    "uploads": UPLOADS,
    "faults": FAULTS,
    "guidance": GUIDANCE,
    "output": OUTPUT,
}


# -- the result ---------------------------------------------------------------------------------
def _section_class(section: str):
    fields = []
    for name, key in SCHEMA[section].items():
        if key.required:
            fields.append((name, object))
        else:
            fields.append((name, object, field(default=key.default)))
    # required fields first, as dataclasses demand
    fields.sort(key=lambda f: len(f) == 3)
    return dataclasses.make_dataclass(section.capitalize() + "Section", fields, frozen=True)


SECTION_CLASSES = {s: _section_class(s) for s in SCHEMA}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: one frozen section object per TOML table, plus where it came from."""

    scenario: object
    trajectory: object
    truth: object
    filter: object
    clock: object
    instrument: object
    schedule: object
    uploads: object
    faults: object
    output: object
    guidance: object = None
    source: str = "<memory>"

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def seed(self) -> int:
        return self.scenario.seed

    @property
    def days(self) -> float:
        return self.scenario.days

    def replace(self, **sections) -> "Scenario":
        """A copy with some fields changed: `replace(scenario={"seed": 3}, filter={...})`.

        Values are validated as if they came from a file. A change of `trajectory.kind` drops the
        old kind's own keys that the call does not give again (they would be refused).
        """
        data = self.to_dict()
        for sec, changes in sections.items():
            if sec not in SCHEMA:
                raise ScenarioError(f"{self.source}: unknown section [{sec}]")
            data[sec].update(changes)
        kind = data["trajectory"]["kind"]
        for sec, spec in SCHEMA.items():
            for name, key in spec.items():
                if not key.applies_to(kind) and name not in sections.get(sec, {}):
                    data[sec].pop(name, None)
        return from_dict(data, source=self.source)

    def to_dict(self) -> dict:
        """Plain nested dict (lists for vectors), the inverse of `from_dict`."""
        out = {}
        for sec in SCHEMA:
            obj = getattr(self, sec)
            # keys of the other trajectory kind are left out (given, they would be refused)
            out[sec] = {name: _plain(getattr(obj, name)) for name, key in SCHEMA[sec].items()
                        if key.applies_to(self.trajectory.kind)}
            if sec == "truth":
                out[sec]["manoeuvres"] = [{"day": d, "dv_mps": list(dv)}
                                          for d, dv in obj.manoeuvres]
            if sec == "uploads":
                out[sec]["manoeuvres"] = [{"day": d, "dv_mps": list(dv)}
                                          for d, dv in obj.manoeuvres]
                out[sec]["commands"] = [{"day": d, "command": c, "pulsar": p}
                                        for d, c, p in obj.commands]
        return out


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def from_dict(data: dict, source: str = "<memory>", complete: bool = False) -> Scenario:
    """Validate a parsed TOML document and build the `Scenario`.

    Raises
    ------
    ScenarioError
        Unknown section or key, missing required key, wrong type or out-of-range value; the
        message names `source` and the dotted key. With `complete`, every key that applies to
        the trajectory kind must be given (a file; see `loads`), else defaults fill the gaps.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a TOML document of tables")
    unknown = [s for s in data if s not in SCHEMA]
    if unknown:
        if not isinstance(data[unknown[0]], dict):   # a bare key above every table
            where = ("; it belongs in [scenario]: [scenario] extends = \"<base>\""
                     if unknown[0] == "extends" else "")
            raise ScenarioError(f"{source}: key {unknown[0]!r} outside any section{where}; "
                                f"known sections: {', '.join(SCHEMA)}")
        raise ScenarioError(f"{source}: unknown section [{unknown[0]}]; "
                            f"known sections: {', '.join(SCHEMA)}")
    trajectory = data.get("trajectory")
    file_kind = trajectory.get("kind") if isinstance(trajectory, dict) else None
    sections = {}
    for sec, spec in SCHEMA.items():
        table = data.get(sec, {})
        if not isinstance(table, dict):
            raise ScenarioError(f"{source}: [{sec}] must be a table")
        for given in table:
            if given not in spec:
                close = [k for k in spec if k.split("_")[0] == given.split("_")[0]]
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ScenarioError(f"{source}: unknown key {sec}.{given}{hint}; "
                                    f"known keys in [{sec}]: {', '.join(spec)}")
        values = {}
        for name, key in spec.items():
            where = f"{source}: {sec}.{name}"
            if name not in table:
                if key.required or (complete and key.required_in_file_of(file_kind)):
                    raise ScenarioError(f"{where}: required key missing (a scenario file gives "
                                        f"every key, or says [scenario] extends = \"<base>\")")
                values[name] = key.default
                continue
            value = coerce(key.kind, table[name], where)
            msg = key.problem(value)
            if msg:
                raise ScenarioError(f"{where}: {msg}")
            values[name] = value
        sections[sec] = SECTION_CLASSES[sec](**values)
    _cross_checks(sections, source)
    _check_trajectory_kind_keys(sections, data, source)
    lim.check_run(sections, source)
    return Scenario(**sections, source=source)


def _check_trajectory_kind_keys(s: dict, data: dict, source: str) -> None:
    """A key that the run's trajectory kind does not use is refused when the file gives it."""
    kind = s["trajectory"].kind
    for sec, spec in SCHEMA.items():
        given = data.get(sec) if isinstance(data.get(sec), dict) else {}
        for name, key in spec.items():
            value = getattr(s[sec], name)
            if name in given and value not in ("", 0.0) and not key.applies_to(kind):
                raise ScenarioError(f"{source}: {sec}.{name}: given, but trajectory.kind = "
                                    f"{kind!r} does not use it "
                                    f"(only {', '.join(sorted(key.only_for))})")


def _cross_checks(s: dict, source: str) -> None:
    sched = s["schedule"]
    if sched.dwell_s > s["scenario"].days * DAY_S:
        raise ScenarioError(f"{source}: schedule.dwell_s: one dwell ({sched.dwell_s} s) is longer "
                            f"than the run (scenario.days = {s['scenario'].days})")
    f = s["filter"]
    n_sub = f.cycle_s / f.step_s
    if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
        raise ScenarioError(f"{source}: filter.step_s: {f.step_s} s must divide "
                            f"filter.cycle_s = {f.cycle_s} s")
    if sched.dwell_s < 2 * f.cycle_s:
        raise ScenarioError(f"{source}: schedule.dwell_s: {sched.dwell_s} s must span at least "
                            f"two navigator cycles (filter.cycle_s = {f.cycle_s} s)")
    every = s["output"].timeline_every_s
    if every > 0 and abs(every / f.cycle_s - whole_cycles(every, f.cycle_s)) > 1e-9:
        raise ScenarioError(f"{source}: output.timeline_every_s: {every} s is not a whole number "
                            f"of navigator cycles (filter.cycle_s = {f.cycle_s} s)")
    for day, _dv in s["truth"].manoeuvres:
        if not day < s["scenario"].days:
            raise ScenarioError(f"{source}: truth.manoeuvres: manoeuvre at day {day} is not "
                                f"inside the run (scenario.days = {s['scenario'].days})")
    for day in s["faults"].reset_days:
        if not day < s["scenario"].days:
            raise ScenarioError(f"{source}: faults.reset_days: reset at day {day} is not inside "
                                f"the run (scenario.days = {s['scenario'].days})")
    for g in s["faults"].instrument_gaps_days:
        if g[1] > s["scenario"].days:
            raise ScenarioError(f"{source}: faults.instrument_gaps_days: gap {list(g)} ends after "
                                f"the run (scenario.days = {s['scenario'].days})")


def _parse(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: not valid TOML: nested too deeply") from None


def _resolve(data: dict, source: str, depth: int = 0) -> tuple[dict, bool]:
    """(document with its `extends` base merged in, whether it must be complete).

    `[scenario] extends = "<packaged name>"` takes every key the file leaves out from that
    scenario; `extends = "defaults"` from the schema defaults (docs/scenarios.md). A file without
    `extends` must give every key, so a truncated file is an error, not a run on defaults.
    """
    head = data.get("scenario") if isinstance(data.get("scenario"), dict) else {}
    if "extends" not in head:
        return data, True
    base_name = head.pop("extends")
    if not isinstance(base_name, str):
        raise ScenarioError(f"{source}: scenario.extends: must be a string, got {base_name!r}")
    if base_name == "defaults":
        return data, False
    base_path = packaged_path(base_name)
    if base_path is None or depth > 4:
        raise ScenarioError(f"{source}: scenario.extends: {base_name!r} is not a packaged "
                            f"scenario (packaged: {', '.join(packaged_names())}, or 'defaults')"
                            if base_path is None else f"{source}: scenario.extends: chain too long")
    base, complete = _resolve(_parse(base_path.read_text(encoding="utf-8"), str(base_path)),
                              str(base_path), depth + 1)
    merged = {sec: dict(t) if isinstance(t, dict) else t for sec, t in base.items()}
    for sec, table in data.items():
        if isinstance(table, dict) and isinstance(merged.get(sec), dict):
            merged[sec].update(table)
        else:
            merged[sec] = table
    return merged, complete


def loads(text: str, source: str = "<string>") -> Scenario:
    """Parse scenario TOML text: a complete scenario, or one that says what it `extends`."""
    data, complete = _resolve(_parse(text, source), source)
    return from_dict(data, source=source, complete=complete)


MAX_SCENARIO_BYTES = 1024**2          # the packaged scenarios are ~5 kB


def load(path) -> Scenario:
    """Load a scenario file (a path, or the name of one shipped with the package)."""
    p = Path(path)
    if len(str(path)) > 4096:
        raise ScenarioError(f"scenario path of {len(str(path))} characters: above the limit 4096")
    try:
        exists = p.exists()
    except OSError as exc:
        raise ScenarioError(f"{str(path)[:80]}...: bad path: {exc.strerror}") from None
    if not exists:
        packaged = packaged_path(str(path))
        if packaged is None:
            raise ScenarioError(f"{path}: no such scenario file, and no packaged scenario of that "
                                f"name (packaged: {', '.join(packaged_names())})")
        p = packaged
    if not p.is_file():
        raise ScenarioError(f"{p}: not a regular file (a directory, FIFO or device is refused)")
    if p.stat().st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{p}: {p.stat().st_size} bytes, above the limit "
                            f"{MAX_SCENARIO_BYTES} bytes for a scenario file")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    return loads(text, source=str(p))


def packaged_names() -> list[str]:
    """Names of the scenarios shipped in `sim/scenarios/` (without `.toml`)."""
    root = resources.files("sim") / "scenarios"
    return sorted(f.name[:-5] for f in root.iterdir() if f.name.endswith(".toml"))


def packaged_path(name: str):
    """Path of a packaged scenario by name (`cruise_to_mars` or `cruise_to_mars.toml`), or None."""
    stem = name[:-5] if name.endswith(".toml") else name
    if "/" in stem or "\\" in stem:
        return None
    f = resources.files("sim") / "scenarios" / f"{stem}.toml"
    return Path(str(f)) if f.is_file() else None


def load_default() -> Scenario:
    """The embedded default: cruise to Mars."""
    return load(packaged_path(DEFAULT_SCENARIO))
