"""Every checked navigator-config field refuses the values outside its domain with one message
naming the field, and accepts the edge of the domain.

Truth: the physical meaning of each field (a duration, a sigma, a PSD or a step is a finite
positive number; a noise level, a slew, an area-to-mass ratio, an execution error is finite and
may be zero; a capacity or an iteration count is at least 1; a probability is in (0, 1)) and
the documented contract of NavigatorConfig.check: "Raise ConfigError naming the first invalid
field", in the form "navigator config: <field> must be ...".
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from flightnav.config import ConfigError, NavigatorConfig

POSITIVE = ["filter.ambiguity_n_sigma", "filter.coast_limit_s", "filter.degraded_pos_sigma_m",
            "filter.tracking_window_n_sigma", "filter.tracking_max_prior_sigma_cycles",
            "dynamics.step_s", "schedule.dwell_s", "timing.validity_ms_s", "timing.validity_fd_s",
            "guidance.dv_max_mps", "guidance.tol_b_m", "guidance.step_s"]
NON_NEGATIVE = ["noise.accel_psd_m2_s3", "noise.clock_h0_s", "noise.clock_h_minus2_hz",
                "noise.srp_scale_psd_1_s", "dynamics.cr_apriori", "dynamics.area_to_mass_m2_kg",
                "schedule.slew_s", "guidance.sigma_mag_frac", "guidance.sigma_point_rad",
                "guidance.sigma_fixed_mps"]
AT_LEAST_ONE = ["filter.reject_log_capacity", "schedule.max_holdoff_dwells",
                "schedule.dwell_buffer_events", "schedule.min_events", "guidance.max_iter",
                "timing.suspect_after_rejections", "timing.pending_capacity"]
PROBABILITY = ["filter.gate_probability", "filter.tracking_false_alarm"]


def _with(field, value):
    base = NavigatorConfig()
    if "." not in field:
        return dataclasses.replace(base, **{field: value})
    part, name = field.split(".")
    return dataclasses.replace(base, **{part: dataclasses.replace(getattr(base, part),
                                                                 **{name: value})})


def _message(field, value):
    with pytest.raises(ConfigError) as err:
        _with(field, value).check()
    assert "\n" not in str(err.value)
    return str(err.value)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
@pytest.mark.parametrize("field", ["cycle_s"] + POSITIVE)
def test_a_positive_field_refuses_zero_negative_nan_and_inf(field, value):
    assert _message(field, value) == (f"navigator config: {field} must be finite and > 0, "
                                      f"got {value!r}")


@pytest.mark.parametrize("value", [-1e-12, math.nan, math.inf])
@pytest.mark.parametrize("field", NON_NEGATIVE)
def test_a_non_negative_field_refuses_negative_nan_and_inf_and_reads_zero(field, value):
    assert _message(field, value) == (f"navigator config: {field} must be finite and >= 0, "
                                      f"got {value!r}")
    _with(field, 0.0).check()


@pytest.mark.parametrize("field", AT_LEAST_ONE)
def test_a_count_refuses_zero_and_reads_one(field):
    assert _message(field, 0) == f"navigator config: {field} must be >= 1"
    _with(field, 1).check()


@pytest.mark.parametrize("value", [0.0, 1.0, -0.5, 1.5])
@pytest.mark.parametrize("field", PROBABILITY)
def test_a_probability_is_inside_zero_one(field, value):
    assert _message(field, value) == (f"navigator config: {field} must be in (0, 1), "
                                      f"got {value!r}")
    _with(field, 1e-24).check()
    _with(field, math.nextafter(1.0, 0.0)).check()


def test_the_tracking_window_stays_below_half_a_cycle():
    # a window of n sigma of the prior, 4 x 0.125 = 0.5 cycles, is the whole ambiguity: refused
    base = NavigatorConfig()
    f = dataclasses.replace(base.filter, tracking_window_n_sigma=4.0,
                            tracking_max_prior_sigma_cycles=0.125)
    with pytest.raises(ConfigError, match="must stay below half a cycle, got 4.0 \\* 0.125"):
        dataclasses.replace(base, filter=f).check()
    f = dataclasses.replace(f, tracking_max_prior_sigma_cycles=math.nextafter(0.125, 0.0))
    dataclasses.replace(base, filter=f).check()


def test_the_integration_step_divides_the_cycle_and_the_dwell_spans_two_cycles():
    cycle = NavigatorConfig().cycle_s
    _with("dynamics.step_s", cycle / 5).check()
    assert _message("dynamics.step_s", cycle * 0.4) == (
        f"navigator config: dynamics.step_s ({cycle * 0.4}) must divide cycle_s ({cycle})")
    assert "must divide cycle_s" in _message("dynamics.step_s", 2 * cycle)   # fewer than one
    _with("schedule.dwell_s", 2 * cycle).check()
    assert _message("schedule.dwell_s", 2 * cycle - 1) == (
        f"navigator config: schedule.dwell_s ({2 * cycle - 1}) must span at least two cycles "
        f"of {cycle} s")


def test_an_unknown_oscillator_class_is_named():
    msg = _message("noise.oscillator", "rubidium-ish")
    assert msg.startswith("navigator config: noise.oscillator 'rubidium-ish' is not one of ")


def test_manoeuvre_epochs_must_precede_the_bplane_epoch():
    base = NavigatorConfig()
    ok = dataclasses.replace(base.guidance, tcm_epochs_s=(1.0, 2.0), t_bplane_s=3.0)
    dataclasses.replace(base, guidance=ok).check()
    bad = dataclasses.replace(ok, tcm_epochs_s=(1.0, 3.0))
    with pytest.raises(ConfigError, match="tcm_epochs_s must all precede guidance.t_bplane_s"):
        dataclasses.replace(base, guidance=bad).check()
