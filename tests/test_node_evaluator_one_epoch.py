"""The all-nodes ephemeris call with a single epoch: the same positions as the scalar call.

`NodeEvaluator.positions_into` accepts 1 to max_nodes epochs (its docstring: epochs (m,),
more than max_nodes refused); with m = 1 it must give what `OnboardEphemeris.positions_into`
gives at that epoch, to the 2e-3 m the two evaluation orders differ by in rounding (the
vector path against DE421 is tests/test_ephemeris_onboard.py's).
"""

import numpy as np

from ephemeris.onboard import STATUS_OK, default_onboard


def test_one_epoch_is_accepted_and_matches_the_scalar_call():
    eph = default_onboard()
    ev = eph.node_evaluator(8)
    n = len(eph.bodies)
    t = np.array([eph.start_s + 123456.0])
    out = np.full((8, n, 3), np.nan)
    assert ev.positions_into(t, out) == STATUS_OK
    one = np.empty((n, 3))
    assert eph.positions_into(float(t[0]), one) == STATUS_OK
    np.testing.assert_allclose(out[0], one, rtol=0, atol=2e-3)
    assert np.all(np.isnan(out[1:]))
