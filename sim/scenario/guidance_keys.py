"""The [guidance] section of the scenario schema (onboard TCMs and burn execution errors).

Same form as `sim.scenario.schema.SCHEMA` (key -> (kind, default, check)); kept apart so that the
schema module stays small.
"""

from __future__ import annotations

from flightnav.config import GuidanceConfig

_G = GuidanceConfig()           # the one source of the defaults
_DAY_S = 86_400.0


def _positive(v):
    return None if v > 0 else "must be > 0"


def _non_negative(v):
    return None if v >= 0 else "must be >= 0"


GUIDANCE_KEYS = {
    # onboard TCMs to the Mars B-plane (trajectory.kind = "cruise_to_mars" only)
    "enabled": (bool, False, None),
    # TCM epochs: days after the design's departure (>= 0) or before closest approach (< 0)
    "tcm_days": ("floatlist", (15.0, 60.0, -45.0, -8.0), None),
    "aim_from_design": (bool, True, None),      # aim at the design's B-plane, else:
    "aim_b_t_km": (float, 0.0, None),
    "aim_b_r_km": (float, 0.0, None),
    "target_time": (bool, _G.target_time, None),         # also aim at the closest-approach epoch
    "dv_max_mps": (float, _G.dv_max_mps, _positive),
    "max_iter": (int, _G.max_iter, _positive),
    "tol_b_m": (float, _G.tol_b_m, _positive),
    # targeting propagator's Picard segment
    "step_days": (float, _G.step_s / _DAY_S, _positive),
    # execution errors, 1 sigma (truth draws them, the filter adds their covariance)
    "sigma_mag_frac": (float, _G.sigma_mag_frac, _non_negative),
    # pointing: per axis normal to the burn
    "sigma_point_mrad": (float, _G.sigma_point_rad * 1e3, _non_negative),
    "sigma_fixed_mps": (float, _G.sigma_fixed_mps, _non_negative),    # per axis
}
