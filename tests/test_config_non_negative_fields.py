"""A navigator config field that must be finite and >= 0 refuses a negative, an infinite and a
NaN value, naming the field, and accepts 0 (the physical meaning of e.g. the area-to-mass ratio
and the slew time: a zero is a craft without SRP, an instantaneous slew; a negative or an
infinite one is not a craft).
"""

import dataclasses
import math

import pytest

from flightnav.config import ConfigError, DynamicsConfig, NavigatorConfig, ScheduleConfig


@pytest.mark.parametrize("value", [-1e-9, math.inf, math.nan])
@pytest.mark.parametrize("field", ["dynamics.area_to_mass_m2_kg", "schedule.slew_s"])
def test_bad_non_negative_value_is_refused_by_name(field, value):
    part, name = field.split(".")
    base = NavigatorConfig()
    cfg = dataclasses.replace(base, **{part: dataclasses.replace(getattr(base, part),
                                                                 **{name: value})})
    with pytest.raises(ConfigError) as err:
        cfg.check()
    assert field in str(err.value)


def test_zero_is_accepted():
    cfg = NavigatorConfig(dynamics=DynamicsConfig(area_to_mass_m2_kg=0.0),
                          schedule=ScheduleConfig(slew_s=0.0))
    cfg.check()
