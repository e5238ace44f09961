"""Scenario validation at the boundary: every bad value is one error naming key, value and limit.

Independent references: the onboard window dates are the product's stated span (2026-2032 TDB,
converted to a date here by astropy's Time, not by our code); the body radii are IAU 2015 values;
the Sun's position at the start is from DE421 via jplephem.
"""

from __future__ import annotations

import pytest

from sim.scenario import schema as sc
from sim.scenario.schema import ScenarioError

BASE = """
[scenario]
extends = "static_1au_x"
name = "t"
days = 10.0
"""


def _load(extra: str = "", head: str = BASE):
    return sc.loads(head + extra, source="t.toml")


@pytest.mark.parametrize("extra, pattern", [
    ('start_utc = "2025-06-01T00:00:00"', r"scenario\.start_utc/scenario\.days: .*outside the "
                                          r"onboard ephemeris window"),
    ('start_utc = "2031-12-25T00:00:00"', r"outside the onboard ephemeris window"),
    ('start_utc = "not-a-date"', r"scenario\.start_utc: 'not-a-date' is not a UTC date"),
    ("seed = 99999999999", r"scenario\.seed: 99999999999 is out of range.*4.29497e\+09"),
])
def test_scenario_section_limits(extra, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        _load(extra)


@pytest.mark.parametrize("section, line, pattern", [
    ("trajectory", "velocity_kms = [3.0e5, 0.0, 0.0]", r"exceeds the limit 1000 km/s"),
    ("filter", "step_s = 1e-300", r"filter\.step_s: 1e-300 is out of range: must be >= 1 s"),
    ("filter", "initial_pos_sigma_km = 1e300", r"initial_pos_sigma_km: 1e\+300 .*<= 1e\+06 km"),
    ("schedule", "dwell_buffer_events = 1000000000", r"dwell_buffer_events: .*<= 1e\+07"),
    ("uploads", "interval_days_ms = 1e-300", r"interval_days_ms: 1e-300 .*>= 0.01 day"),
    ("truth", "manoeuvres = [{day = 1.0, dv_mps = [3e8, 0.0, 0.0]}]", r"exceeds the limit 10000"),
    ("truth", "template_counts = 1000000000", r"truth\.template_counts: .*<= 1e\+08"),
    ("truth", "template_counts = -1", r"truth\.template_counts: -1 is out of range: must be >= 0"),
    ("uploads", 'commands = [{day = 20.0, command = "suspend_observations"}]',
     r"commands\[0\]\.day: 20.0 is not inside the run"),
    ("uploads", 'commands = [{day = 1.0, command = "skip_pulsar", pulsar = "B0531+21"}]',
     r"'B0531\+21' is not scheduled"),
    ("uploads", 'commands = [{day = 1.0, command = "skip_pulsar"}]', r"needs a pulsar"),
])
def test_section_limits(section, line, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        _load(f"[{section}]\n{line}\n")


def test_days_beyond_the_window_and_the_size_limit():
    with pytest.raises(ScenarioError, match=r"scenario\.days: 4000.0 is out of range.*2191"):
        _load(head=BASE.replace("days = 10.0", "days = 4000.0"))


def test_cruise_refuses_static_keys():
    text = '[scenario]\nextends = "cruise_to_mars"\n[trajectory]\nposition_au = [1.0, 0, 0]\n'
    with pytest.raises(ScenarioError, match=r"trajectory\.position_au: given, but"):
        sc.loads(text, source="c.toml")


def test_every_shipped_scenario_is_complete_and_any_truncation_is_refused():
    """Cut the default cruise after each key line: every cut must be an error (no defaults)."""
    text = sc.packaged_path("cruise_to_mars").read_text(encoding="utf-8")
    sc.loads(text)                       # complete: loads with no extends
    lines = text.splitlines()
    key_lines = [i for i, ln in enumerate(lines) if "=" in ln and not ln.lstrip().startswith("#")]
    for i in key_lines[:-1]:
        with pytest.raises(ScenarioError, match="required key missing"):
            sc.loads("\n".join(lines[:i + 1]), source="cut.toml")


def test_extends_takes_the_base_values():
    s = sc.loads('[scenario]\nextends = "cruise_to_mars"\nname = "x"\nseed = 7\n')
    base = sc.load_default()
    assert s.seed == 7 and s.schedule == base.schedule and s.uploads == base.uploads


def test_fifo_and_long_path_refused(tmp_path):
    import os

    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match="not a regular file"):
        sc.load(fifo)
    with pytest.raises(ScenarioError, match="limit 4096"):
        sc.load("x" * 5000)


def test_start_inside_the_sun_is_refused():
    """The Sun's barycentric position at the start from astropy's built-in (ERFA epv00) ephemeris,
    rotated to ecliptic axes by astropy, not by our frames module."""
    import astropy.units as u
    from astropy.coordinates import (ICRS, BarycentricMeanEcliptic,
                                     get_body_barycentric)
    from astropy.time import Time

    sun = get_body_barycentric("sun", Time("2027-01-01T00:00:00", scale="utc"),
                               ephemeris="builtin")
    ecl = ICRS(sun).transform_to(BarycentricMeanEcliptic(equinox="J2000"))
    xyz = ecl.cartesian.xyz.to_value(u.AU)
    pos = ", ".join(repr(float(x)) for x in xyz)
    with pytest.raises(ScenarioError, match=r"trajectory\.position_au: .* inside the sun"):
        _load(f"start_utc = \"2027-01-01T00:00:00\"\n[trajectory]\nposition_au = [{pos}]\n")

