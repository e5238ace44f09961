"""InjectedStateModel.step with either documented return of the injected propagate.

Reference: the class docstring: ``propagate`` returns (status, x_new, Phi) or (status, x_new,
Phi, tdb_minus_tau_increment_s); "Without an increment, TDB - tau is held at 0".
"""

import numpy as np

from flightnav.state_model import InjectedStateModel


def test_three_returns_get_a_zero_increment_and_four_pass_through():
    x, phi = np.arange(3.0), np.eye(3)
    three = InjectedStateModel(lambda x0, t, dt: (0, x0 + dt, phi), lambda dt: np.eye(3))
    st, xn, ph, inc = three.step(x, 10.0, 2.0)
    assert (st, inc) == (0, 0.0) and xn.tolist() == [2.0, 3.0, 4.0] and ph is phi
    four = InjectedStateModel(lambda x0, t, dt: (3, x0, phi, 1.5e-7), lambda dt: np.eye(3))
    assert four.step(x, 0.0, 1.0)[0] == 3 and four.step(x, 0.0, 1.0)[3] == 1.5e-7
    assert three.process_noise(1.0).shape == (3, 3) and three.propagator is None
