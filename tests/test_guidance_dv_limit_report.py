"""A TCM refused for its delta-v still reports where the craft goes (flightnav.guidance).

Reference: TargetingResult's fields: the miss is "achieved - aim at the last evaluation", and
B.T, B.R are the predicted B-plane "with dv applied" there. With a 0.1 m/s limit on the 1 m/s
error of tests/test_guidance_targeting.py (which needs ~0.64 m/s), the first Newton step already
passes twice the limit and the targeter stops after its first evaluation, made with the guess
dv = 0: so it must report the same achieved B-plane as a solve limited to one iteration from the
same guess (NOT_CONVERGED, which reports its one evaluation), finite, with miss = achieved - aim.
"""

from __future__ import annotations

import math

import numpy as np

from flightnav.guidance import BPlaneTargeter, TargetingConfig, TargetingStatus
from test_guidance_targeting import case  # noqa: F401 (fixture)


def test_a_dv_limit_reports_the_last_evaluations_b_plane(case):  # noqa: F811
    c = case
    aim = (c["aim"].b_dot_t_m, c["aim"].b_dot_r_m)
    lim = BPlaneTargeter(c["prop"], TargetingConfig(dv_max_mps=0.1)).solve(
        c["x_tcm"], c["t_tcm"], c["t_b"], *aim)
    one = BPlaneTargeter(c["prop"], TargetingConfig(max_iter=1)).solve(
        c["x_tcm"], c["t_tcm"], c["t_b"], *aim)
    assert lim.status == TargetingStatus.DV_LIMIT and lim.iterations == 1
    assert one.status == TargetingStatus.NOT_CONVERGED and one.iterations == 1
    assert np.all(lim.dv_mps == 0.0)
    assert math.isfinite(lim.b_dot_t_m) and math.isfinite(lim.b_dot_r_m)
    assert (lim.b_dot_t_m, lim.b_dot_r_m) == (one.b_dot_t_m, one.b_dot_r_m)
    assert lim.miss_b_t_m == lim.b_dot_t_m - aim[0] and lim.miss_b_r_m == lim.b_dot_r_m - aim[1]
    assert abs(lim.miss_b_t_m) + abs(lim.miss_b_r_m) > 1e3         # the 1 m/s error shows
    assert math.isnan(lim.miss_time_s) and math.isnan(lim.t_closest_s)   # no time target
