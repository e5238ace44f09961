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
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from flightnav.config import NavigatorConfig
import sim.scenario.limits as lim
from sim.scenario.limits import PULSAR_NAMES, ScenarioError, in_range as _in, vec_norm_below  # noqa: F401
from sim.scenario.guidance_keys import GUIDANCE_KEYS
from sim.scenario.ground_keys import GROUND_UPLOAD_KEYS
from sim.scenario.truth_keys import TRUTH_KEYS

DEFAULT_SCENARIO = "cruise_to_mars"


# -- the schema ---------------------------------------------------------------------------------
# Each field: (type, default, check) where check(value) returns an error string or None.
_REQUIRED = object()


def _positive(v):
    return None if v > 0 else "must be > 0"


def _non_negative(v):
    return None if v >= 0 else "must be >= 0"


def _prob(v):
    return None if 0.0 < v < 1.0 else "must be in (0, 1)"


def _divides_1s(v):
    return None if v > 0 and 1_000_000_000 % v == 0 else "must be > 0 and divide 1e9 ns exactly"


def _one_of(*options):
    def check(v):
        return None if v in options else f"must be one of {', '.join(map(repr, options))}"
    return check


def _pulsar_list(v):
    if not v:
        return "must name at least one pulsar"
    bad = [p for p in v if p not in PULSAR_NAMES]
    if bad:
        return f"unknown pulsar(s) {bad}; known: {', '.join(PULSAR_NAMES)}"
    if len(set(v)) != len(v):
        return "names a pulsar twice"
    return None


def _gaps(v):
    for g in v:
        if len(g) != 2 or not (0 <= g[0] < g[1]):
            return f"each gap must be [start_day, end_day] with 0 <= start < end, got {g}"
    return None


def _non_negative_list(v):
    return None if all(d >= 0 for d in v) else "days must be >= 0"

def _index_list(v):
    return None if all(i >= 0 for i in v) else "dwell indices must be >= 0"


# The navigator's settings take their defaults from `flightnav.config.NavigatorConfig`, the one
# source of them (the filter, schedule, timing, noise and dynamics keys below).
_NAV = NavigatorConfig()
_DAY_S = 86_400.0

# Section -> key -> (kind, default, check). kind: float, int, str, bool, "vec3", "strlist",
# "floatlist", "gaplist", "intlist", "table".
SCHEMA: dict[str, dict[str, tuple]] = {
    "scenario": {
        "name": (str, _REQUIRED, None),
        "description": (str, "", None),
        "seed": (int, 0, _in(0, lim.MAX_SEED)),
        "days": (float, _REQUIRED, _in(0, lim.MAX_DAYS, "day", True)),
        # Start epoch, UTC ISO 8601; empty: the trajectory's own start (cruise) or 2027-01-01.
        "start_utc": (str, "", None),
    },
    "trajectory": {
        "kind": (str, _REQUIRED, _one_of(*lim.TRAJECTORY_KINDS)),
        # static: initial state in ecliptic J2000 axes, SSB origin; then straight-line motion
        "position_au": ("vec3", (1.0, 0.0, 0.0), vec_norm_below(lim.MAX_DISTANCE_AU, "AU")),
        "velocity_kms": ("vec3", (30.0, 0.0, 0.0), vec_norm_below(lim.MAX_SPEED_KMS, "km/s")),
        # cruise: days after the trajectory's own launch epoch at which the run starts
        "cruise_offset_days": (float, 0.0, _in(0, lim.MAX_DAYS, "day")),
        # oem: CCSDS OEM file the truth flies (path relative to the scenario file)
        "oem_file": (str, "", None),
    },
    "truth": TRUTH_KEYS,                # sim.scenario.truth_keys
    "filter": {
        # what the onboard propagator assumes
        "cr_apriori": (float, _NAV.dynamics.cr_apriori, _in(0, 5)),
        "area_to_mass_m2_kg": (float, _NAV.dynamics.area_to_mass_m2_kg, _in(0, 10, "m^2/kg")),
        # 9th state: scale on nominal SRP
        "estimate_srp_scale": (bool, _NAV.filter.estimate_srp_scale, None),
        # 1 sigma of that scale (nominal 1)
        "initial_srp_scale_sigma": (float, 0.2, _in(0, 10, "", True)),
        # random walk
        "srp_scale_psd_1_s": (float, _NAV.noise.srp_scale_psd_1_s, _in(0, 1e-6, "1/s")),
        # initial knowledge: 1-sigma errors (also the initial covariance)
        "initial_pos_sigma_km": (float, 10.0, _in(0, 1e6, "km", True)),
        "initial_vel_sigma_mps": (float, 0.01, _in(0, 1e4, "m/s", True)),
        "initial_clock_bias_sigma_us": (float, 1.0, _in(0, 1e6, "us", True)),
        # 1e-9 s/s units
        "initial_clock_drift_sigma_ppb": (float, 1.0e-3, _in(0, 1e4, "ppb", True)),
        # initial error drawn from the sigmas above (true) or exactly zero (false)
        "draw_initial_error": (bool, True, None),
        # state-noise compensation: white acceleration PSD per axis the filter assumes
        "process_noise_accel_psd_m2_s3": (float,
            _NAV.noise.accel_psd_m2_s3, _in(0, 1e-6, "m^2/s^3")),
        "gate_probability": (float, _NAV.filter.gate_probability, _prob),  # chi2(1) NIS gate
        # n sigma < c P / 2
        "ambiguity_n_sigma": (float, _NAV.filter.ambiguity_n_sigma, _in(0, 100, "", True)),
        # pulsar-direction errors: estimated as two constant angle states per pulsar (if the
        # navigator offers it), else added to R as (|r| POSERR)^2 when direction_error_in_r
        "direction_error_states": (bool, _NAV.filter.direction_error_states, None),
        # onboard direction propagated by the catalogue/uploaded proper motion to each dwell
        "proper_motion": (bool, _NAV.filter.proper_motion, None),
        "direction_error_in_r": (bool, _NAV.filter.direction_error_in_r, None),
        # navigator executive cycle
        "cycle_s": (float, _NAV.cycle_s, _in(lim.MIN_STEP_S, lim.MAX_CYCLE_S, "s")),
        # propagation step (| cycle)
        "step_s": (float, _NAV.dynamics.step_s, _in(lim.MIN_STEP_S, lim.MAX_CYCLE_S, "s")),
        # one propagation per dwell-and-slew interval, read per cycle (false: one per cycle)
        "propagate_per_dwell": (bool, _NAV.dynamics.propagate_per_dwell, None),
        # no accepted dwell that long: coast
        "coast_limit_days": (float, _NAV.filter.coast_limit_s / _DAY_S, _in(0, 3650, "day", True)),
        # consecutive gate rejections
        "suspect_after_rejections": (int, _NAV.timing.suspect_after_rejections, _in(1, 10_000)),
    },
    "clock": {
        "bias_us": (float, 0.0, _in(-1e6, 1e6, "us")),
        "drift_ppb": (float, 0.0, _in(-1e4, 1e4, "ppb")),                     # 1e-9 s/s
        # the true clock's noise, which the filter also assumes
        "h0_s": (float, _NAV.noise.clock_h0_s, _in(0, 1e-18, "s")),         # white FM, S_y(f) = h0
        # RW FM, h_-2 f^-2
        "h_minus2_hz": (float, _NAV.noise.clock_h_minus2_hz, _in(0, 1e-25, "Hz")),
    },
    "instrument": {
        "kind": (str, "focusing", _one_of("focusing", "collimated")),
        "area_cm2": (float, 50.0, _in(0, 1e5, "cm^2", True)),
        "time_resolution_ns": (int, 100, _divides_1s),
        "dead_time_us": (float, 1.0, _in(0, 1e6, "us")),
        # extra background scale over the instrument kind's nominal (1 = nominal)
        "background_scale": (float, 1.0, _in(0, 1e6)),
        # X-ray flux inputs: "table1" = effective fluxes inferred from the paper's Table 1
        # (sim/data/xray_inputs.toml), "catalogue" = the public catalogue values
        "xray_inputs": (str, "table1", _one_of("table1", "catalogue")),
    },
    "schedule": {
        "pulsars": ("strlist", _NAV.schedule.pulsars, _pulsar_list),
        "dwell_s": (float, _NAV.schedule.dwell_s, _in(0, 1e7, "s", True)),
        "slew_s": (float, _NAV.schedule.slew_s, _in(0, 1e6, "s")),
        "order": (str, _NAV.schedule.order, _one_of("round_robin", "information")),
        # information order: most dwells an observable pulsar may go unobserved
        "max_holdoff_dwells": (int, _NAV.schedule.max_holdoff_dwells, _in(1, 1000)),
        "dwell_buffer_events": (int,
            _NAV.schedule.dwell_buffer_events, _in(1, lim.MAX_BUFFER_EVENTS)),
        # fewer at dwell end: no TOA
        "min_events": (int, _NAV.schedule.min_events, _in(1, lim.MAX_BUFFER_EVENTS)),
        # no dwell on a pulsar closer than this to the Sun seen from the craft (0: no limit)
        "sun_exclusion_deg": (float, _NAV.schedule.sun_exclusion_deg, _in(0, 90, "deg")),
    },
    "uploads": {
        # ground contacts: a fresh timing model for each pulsar every interval, valid for the window
        "enabled": (bool, True, None),
        "first_upload_day": (float, 0.0, _in(0, lim.MAX_DAYS, "day")),
        # millisecond pulsars
        "interval_days_ms": (float, 90.0, _in(lim.MIN_INTERVAL_DAYS, lim.MAX_DAYS, "day")),
        # fast-decaying models (Crab, young)
        "interval_days_fd": (float, 3.0, _in(lim.MIN_INTERVAL_DAYS, lim.MAX_DAYS, "day")),
        "validity_days_ms": (float,
            _NAV.timing.validity_ms_s / _DAY_S, _in(lim.MIN_INTERVAL_DAYS, 3650, "day")),
        "validity_days_fd": (float,
            _NAV.timing.validity_fd_s / _DAY_S, _in(lim.MIN_INTERVAL_DAYS, 3650, "day")),
        "fit_latency_days": (float, 0.0, _in(0, 365, "day")),      # age of the fit when uploaded
        **GROUND_UPLOAD_KEYS,           # sim.scenario.ground_keys: source and the ground programme
        # telecommands: [[uploads.commands]] day = 3.0, command = "suspend_observations"
        # (pulsar = "B1821-24" for clear_suspect / skip_pulsar / unskip_pulsar)
        "commands": ("commands", (), None),
        # commanded burns: [[uploads.manoeuvres]] day = 40.0, dv_mps = [dx, dy, dz] (ICRF): the
        # telecommand goes up on its day, the burn is at the first cycle boundary from that day
        # (the truth flies it with the execution errors of [guidance])
        "manoeuvres": ("manoeuvres", (), None),
    },
    "faults": {
        "instrument_gaps_days": ("gaplist", (), _gaps),       # [[start_day, end_day], ...]
        "outlier_dwells": ("intlist", (), _index_list),       # dwells whose events are shifted
        "outlier_shift_us": (float, 200.0, _in(-1e6, 1e6, "us")),
        "reset_days": ("floatlist", (), _non_negative_list),
        "reset_checkpoint": (str, "last", _one_of("last", "corrupted", "none")),
        "checkpoint_every_days": (float, 1.0, _in(0.01, lim.MAX_DAYS, "day")),
        "state_uplink_after_nav_fault_days": (float, 1.0, None),
    },
    "guidance": GUIDANCE_KEYS,          # sim.scenario.guidance_keys
    "output": {
        "timeline_every_s": (float, 0.0, _in(0, lim.MAX_DAYS * _DAY_S, "s")),
    },
}


# -- the result ---------------------------------------------------------------------------------
def _section_class(section: str):
    fields = []
    for key, (kind, default, _check) in SCHEMA[section].items():
        if default is _REQUIRED:
            fields.append((key, object))
        else:
            fields.append((key, object, field(default=default)))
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
        for (sec, key), kinds in lim.KIND_ALLOWED.items():
            if kind not in kinds and key not in sections.get(sec, {}):
                data[sec].pop(key, None)
        return from_dict(data, source=self.source)

    def to_dict(self) -> dict:
        """Plain nested dict (lists for vectors), the inverse of `from_dict`."""
        out = {}
        for sec in SCHEMA:
            obj = getattr(self, sec)
            # keys of the other trajectory kind are left out (given, they would be refused)
            out[sec] = {k: _plain(getattr(obj, k)) for k in SCHEMA[sec]
                        if self.trajectory.kind in lim.KIND_ALLOWED.get((sec, k), lim.TRAJECTORY_KINDS)}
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
    from sim.scenario.coerce import _coerce

    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a TOML document of tables")
    unknown = [s for s in data if s not in SCHEMA]
    if unknown:
        raise ScenarioError(f"{source}: unknown section [{unknown[0]}]; "
                            f"known sections: {', '.join(SCHEMA)}")
    sections = {}
    for sec, spec in SCHEMA.items():
        table = data.get(sec, {})
        if not isinstance(table, dict):
            raise ScenarioError(f"{source}: [{sec}] must be a table")
        for key in table:
            if key not in spec:
                close = [k for k in spec if k.split("_")[0] == key.split("_")[0]]
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ScenarioError(f"{source}: unknown key {sec}.{key}{hint}; "
                                    f"known keys in [{sec}]: {', '.join(spec)}")
        values = {}
        for key, (kind, default, check) in spec.items():
            where = f"{source}: {sec}.{key}"
            if key not in table:
                if default is _REQUIRED or (complete and lim.required_in_complete_file(data, sec, key)):
                    raise ScenarioError(f"{where}: required key missing (a scenario file gives "
                                        f"every key, or says [scenario] extends = \"<base>\")")
                values[key] = default
                continue
            value = _coerce(kind, table[key], where)
            if check is not None:
                msg = check(value)
                if msg:
                    raise ScenarioError(f"{where}: {msg}")
            values[key] = value
        sections[sec] = SECTION_CLASSES[sec](**values)
    _cross_checks(sections, source)
    lim.check_run(sections, {sec: set(t) for sec, t in data.items() if isinstance(t, dict)},
                  source)
    return Scenario(**sections, source=source)


def _cross_checks(s: dict, source: str) -> None:
    sched = s["schedule"]
    if sched.dwell_s > s["scenario"].days * 86_400.0:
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
    if every > 0 and abs(every / f.cycle_s - round(every / f.cycle_s)) > 1e-9:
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
