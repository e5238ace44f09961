"""The guidance part of the flight load: the aim point the ground computes and the TCM plan.

Aim point: the design's B-plane (`design_aim`: the design cruise propagated with the design's
forces, DE421 Mars, ecliptic reference) at the B-plane epoch ``t_b`` (the design's Mars SOI
entry) unless the scenario gives one; the TCM epochs relative to the design's departure or closest
approach. `sim.scenario.specs.guidance_config` packs both into the flight's `GuidanceConfig`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.bplane import BPlaneStatus, planet_relative_bplane
from sim.truth.cruise_design import load_design
from sim.truth.dynamics import default_positions, propagate_truth, TruthForceModel

REFERENCE = "ecliptic"


def tcm_epochs_s(tcm_days, design) -> tuple:
    """TCM epochs (TDB s): day >= 0 after the design's departure, < 0 before closest approach."""
    return tuple(design["departure_s"] + d * DAY_S if d >= 0 else
                 design["closest_approach_s"] + d * DAY_S for d in tcm_days)


def _mars(t_s):
    de = default_positions()
    i = list(de.bodies).index("mars")
    rb, vb = np.zeros((len(de.bodies), 3)), np.zeros((len(de.bodies), 3))
    if de.posvel_into(t_s, rb, vb) != 0:
        raise ValueError(f"arrival: epoch {t_s} s TDB outside the truth ephemeris")
    return rb[i], vb[i], float(de.gm_m3s2[i])


def bplane_km(r, v, t_b, mars_offset=None):
    """(B.T, B.R) km of an SSB state at t_b, and the BPlane.

    Relative to DE421's Mars (the flight's and the ground's), or, with `mars_offset` = (position
    m, velocity m/s) of some Mars minus DE421's, relative to that Mars (the truth's, say)."""
    mr, mv, gm = _mars(t_b)
    if mars_offset is not None:
        mr, mv = mr + mars_offset[0], mv + mars_offset[1]
    bp = planet_relative_bplane(r, v, mr, mv, gm, REFERENCE, t_b)
    return np.array([bp.b_dot_t_m, bp.b_dot_r_m]) / 1e3, bp


@lru_cache(maxsize=2)
def design_aim(design_version: str):
    """(B.T km, B.R km, closest-approach TDB s, t_b) of the design cruise (design forces)."""
    d = load_design()
    t_b = float(d["t_end_s"])
    tr = propagate_truth(np.array(d["r0_m"]), np.array(d["v0_mps"]), d["t_start_s"], t_b + 60.0,
                         TruthForceModel())
    r, v = tr.state(t_b)
    b, bp = bplane_km(r, v, t_b)
    if bp.status != BPlaneStatus.OK:
        raise ValueError(f"arrival: the design's B-plane failed ({bp.status.name})")
    return float(b[0]), float(b[1]), t_b + float(bp.time_to_periapsis_s), t_b
