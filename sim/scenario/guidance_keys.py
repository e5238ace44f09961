"""The [guidance] table: onboard trajectory-correction manoeuvres and burn execution errors.

The defaults come from `flightnav.config.GuidanceConfig`, the one source of them.
"""

from __future__ import annotations

from ephemeris.constants import DAY_S
from flightnav.config import GuidanceConfig
from sim.scenario.checks import non_negative, positive
from sim.scenario.key import Key, Section

_G = GuidanceConfig()

GUIDANCE = Section(
    "Onboard trajectory-correction manoeuvres (TCMs) to the Mars B-plane, and the execution "
    "errors of every burn.", {
        "enabled": Key(bool, False, "-",
                       meaning="onboard TCMs on (trajectory.kind = cruise_to_mars only)"),
        "tcm_days": Key("floatlist", (15.0, 60.0, -45.0, -8.0), "day",
                        meaning="TCM epochs: days after the design's departure (>= 0) or before "
                                "its closest approach (< 0)"),
        "aim_from_design": Key(bool, True, "-",
                               meaning="aim at the design cruise's B-plane (else the two keys "
                                       "below)"),
        "aim_b_t_km": Key(float, 0.0, "km", meaning="aimed B.T (ecliptic reference)"),
        "aim_b_r_km": Key(float, 0.0, "km", meaning="aimed B.R (ecliptic reference)"),
        "target_time": Key(bool, _G.target_time, "-",
                           meaning="also aim at the design's closest-approach epoch"),
        "dv_max_mps": Key(float, _G.dv_max_mps, "m/s", check=positive,
                          meaning="largest delta-v one TCM may command"),
        "max_iter": Key(int, _G.max_iter, "-", check=positive,
                        meaning="differential-correction iterations per TCM"),
        "tol_b_m": Key(float, _G.tol_b_m, "m", check=positive,
                       meaning="convergence tolerance on B.T and B.R"),
        "step_days": Key(float, _G.step_s / DAY_S, "day", check=positive,
                         meaning="Picard segment of the targeting propagator"),
        "sigma_mag_frac": Key(float, _G.sigma_mag_frac, "-", check=non_negative,
                              meaning="execution error, 1 sigma: fraction of the burn magnitude"),
        "sigma_point_mrad": Key(float, _G.sigma_point_rad * 1e3, "mrad", check=non_negative,
                                meaning="execution error, 1 sigma: pointing per axis normal to "
                                        "the burn"),
        "sigma_fixed_mps": Key(float, _G.sigma_fixed_mps, "m/s", check=non_negative,
                               meaning="execution error, 1 sigma: fixed, per axis"),
    })
