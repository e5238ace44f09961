"""`bplane`'s input guard, each bad input alone, next to a good hyperbolic state.

Reference: `BPlaneStatus.DEGENERATE`'s documented meaning ("... or non-finite input") and the
docstring ("Never raises: a state without a B-plane returns its status and NaNs"); a positive
gravitational parameter is the physics' requirement. v_inf of the good case is checked against
the energy integral v_inf^2 = v^2 - 2 mu / r (hand derivation).
"""

import math

import numpy as np
import pytest

from flightnav.bplane import BPlaneStatus, bplane

MU_MARS = 4.282837e13
R = np.array([-2.0e9, 3.0e7, 1.0e6])
V = np.array([4000.0, 0.0, 300.0])


@pytest.mark.parametrize("case", ["r_short", "v_long", "r_nan", "v_inf", "mu_zero", "mu_negative",
                                  "mu_nan"])
def test_each_bad_input_alone_is_degenerate(case):
    r, v, mu = R.copy(), V.copy(), MU_MARS
    if case == "r_short":
        r = r[:2]
    elif case == "v_long":
        v = np.append(v, 0.0)
    elif case == "r_nan":
        r[1] = np.nan
    elif case == "v_inf":
        v[2] = np.inf
    elif case == "mu_zero":
        mu = 0.0
    elif case == "mu_negative":
        mu = -MU_MARS
    else:
        mu = math.nan
    b = bplane(r, v, mu)
    assert b.status == BPlaneStatus.DEGENERATE
    assert math.isnan(b.b_dot_t_m) and math.isnan(b.v_inf_mps)


def test_good_state_has_a_bplane():
    b = bplane(R, V, MU_MARS)
    assert b.status == BPlaneStatus.OK
    v_inf = math.sqrt(float(V @ V) - 2 * MU_MARS / math.sqrt(float(R @ R)))
    assert b.v_inf_mps == pytest.approx(v_inf, rel=1e-12)
    assert math.isfinite(b.b_dot_t_m) and math.isfinite(b.b_dot_r_m)
