"""`--set SECTION.KEY=VALUE` for the analysis commands: scenario values changed from the command
line, VALUE in TOML syntax (`--set instrument.area_cm2=100`,
`--set 'schedule.pulsars=["B1937+21","J0437-4715"]'`), validated by the scenario's own key
tables as a file's would be (a wrong key or value is a `ScenarioError` naming it)."""

from __future__ import annotations

import tomllib

from sim.cli.checks import FlagError

# the trade's short names for the keys a mission is sized on
ALIASES = {"area": "instrument.area_cm2", "dwell": "schedule.dwell_s",
           "pulsars": "schedule.pulsars", "cycle": "filter.cycle_s",
           "slew": "schedule.slew_s", "days": "scenario.days"}
# not a scenario key: multiplies both noise coefficients of [clock] (an oscillator class better
# or worse than the scenario's by that factor in Allan variance)
CLOCK_FACTOR = "clock_factor"


def parse_value(flag: str, text: str):
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        # a bare word or a list of names: taken as a string, or comma-separated strings
        t = text.strip()
        if "," in t:
            return [s.strip() for s in t.split(",") if s.strip()]
        if t and all(c.isalnum() or c in "+-_." for c in t):
            return t
        raise FlagError(f"{flag} {text!r}: not a TOML value") from None


def split_key(flag: str, key: str) -> tuple[str, str]:
    key = ALIASES.get(key.strip(), key.strip())
    if key == CLOCK_FACTOR:
        return CLOCK_FACTOR, ""
    section, dot, name = key.partition(".")
    if not dot or not section or not name:
        raise FlagError(f"{flag} {key!r}: expected SECTION.KEY (e.g. instrument.area_cm2) or one "
                        f"of {', '.join([*ALIASES, CLOCK_FACTOR])}")
    return section, name


def apply_one(scn, flag: str, key: str, value):
    """The scenario with one key changed (`key` dotted or an alias)."""
    section, name = split_key(flag, key)
    if section == CLOCK_FACTOR:
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise FlagError(f"{flag} clock_factor={value!r}: expected a number") from None
        if not f > 0:
            raise FlagError(f"{flag} clock_factor={value!r}: must be > 0")
        return scn.replace(clock={"h0_s": scn.clock.h0_s * f,
                                  "h_minus2_hz": scn.clock.h_minus2_hz * f})
    if section == "schedule" and name == "pulsars" and isinstance(value, str):
        value = [value]
    return scn.replace(**{section: {name: value}})


def apply_settings(scn, items):
    """The scenario with each KEY=VALUE of `items` applied in order."""
    for item in items or ():
        key, sep, text = item.partition("=")
        if not sep:
            raise FlagError(f"--set {item!r}: expected SECTION.KEY=VALUE")
        scn = apply_one(scn, "--set", key, parse_value("--set", text))
    return scn
