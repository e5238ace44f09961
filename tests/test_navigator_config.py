"""Navigator configuration: checked once at construction, errors name the field."""

import dataclasses

import numpy as np
import pytest

from flightnav.config import (ConfigError, DynamicsConfig, FilterConfig, NavigatorConfig,
                              ScheduleConfig, TimingConfig)


def test_defaults_are_valid():
    NavigatorConfig().check()


def test_limits_themselves_are_valid():
    """Each documented bound is inclusive: one event, one dwell of hold-off, one buffer slot."""
    sched = ScheduleConfig(min_events=1, max_holdoff_dwells=1, dwell_buffer_events=1)
    dataclasses.replace(NavigatorConfig(), schedule=sched).check()


@pytest.mark.parametrize("change, field", [
    ({"cycle_s": 0.0}, "cycle_s"),
    ({"cycle_s": float("nan")}, "cycle_s"),
    ({"cycle_s": 1e-10 + 2500.0}, "whole number of ns"),
    ({"filter": FilterConfig(gate_probability=1.0)}, "filter.gate_probability"),
    ({"filter": FilterConfig(ambiguity_n_sigma=-1.0)}, "filter.ambiguity_n_sigma"),
    ({"dynamics": DynamicsConfig(step_s=1000.0)}, "dynamics.step_s"),
    ({"schedule": ScheduleConfig(dwell_s=3000.0)}, "schedule.dwell_s"),
    ({"schedule": ScheduleConfig(pulsars=("B1937+21", "B1937+21"))}, "schedule.pulsars"),
    ({"schedule": ScheduleConfig(order="random")}, "schedule.order"),
    ({"schedule": ScheduleConfig(dwell_buffer_events=0)}, "schedule.dwell_buffer_events"),
    ({"schedule": ScheduleConfig(min_events=0)}, "schedule.min_events"),
    ({"timing": TimingConfig(validity_ms_s=-1.0)}, "timing.validity_ms_s"),
    ({"timing": TimingConfig(suspect_after_rejections=0)}, "timing.suspect_after_rejections"),
])
def test_bad_values_raise_config_error_naming_the_field(change, field):
    cfg = dataclasses.replace(NavigatorConfig(), **change)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        cfg.check()


def test_navigator_refuses_mismatched_pulsars_and_bad_p0():
    from ephemeris.onboard import OnboardEphemeris
    from ephemeris.pulsars import load_catalogue
    from flightnav.navigator import Navigator

    cat = load_catalogue()
    eph = OnboardEphemeris.load_default()
    cfg = NavigatorConfig()
    pulsars = [cat[n] for n in cfg.schedule.pulsars]
    x0 = np.zeros(9)
    x0[0] = 1.5e11
    with pytest.raises(ConfigError, match="schedule.pulsars"):
        Navigator(cfg, pulsars[::-1], eph, x0, np.eye(9))
    bad = np.eye(9)
    bad[0, 0] = -1.0
    with pytest.raises(ConfigError, match="P0"):
        Navigator(cfg, pulsars, eph, x0, bad)
    with pytest.raises(ConfigError, match="x0"):
        Navigator(cfg, pulsars, eph, x0[:6], np.eye(9))
