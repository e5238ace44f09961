"""A scalar update whose innovation variance is below 1 (in the measurement's unit) is used.

S = H P H' + R only has to be positive; with P = diag(0.04, 0.09) and R = 0.01 (m^2, say) S is
0.05. The expectation is the scalar Kalman update in closed form, exact in fractions: gain
K = P H' / S, posterior x = x + K (z - H x), P' = P - K H P, for H = (1, 0); to a few ulps
(1e-15 on x ~ 1.2, 1e-17 on P ~ 0.008: the Joseph form's rounding).
"""

from fractions import Fraction as Fr

import numpy as np

from flightnav.ekf import NavEKF
from flightnav.status import EkfStatus


def test_update_with_innovation_variance_below_one_is_the_kalman_update():
    f = NavEKF(2, lambda x, t_s, dt_s: (0, x, np.eye(2)), lambda dt_s: np.zeros((2, 2)))
    f.initialise(np.array([1.0, 2.0]), np.diag([0.04, 0.09]))
    status = f.update(1.3, np.array([1.0, 0.0]), 0.01, hx=1.0, gate=False)
    assert status == EkfStatus.OK
    s = Fr(0.04) + Fr(0.01)
    k0 = Fr(0.04) / s
    assert abs(f.x[0] - float(1 + k0 * (Fr(1.3) - 1))) < 1e-15
    assert f.x[1] == 2.0
    assert abs(f.P[0, 0] - float(Fr(0.04) - k0 * Fr(0.04))) < 1e-17
    assert abs(f.P[1, 1] - 0.09) < 1e-17 and f.P[0, 1] == 0.0
