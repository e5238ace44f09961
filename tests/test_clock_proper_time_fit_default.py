"""The dwell's TDB - tau polynomial by default: the least-squares quadratic through the samples.

flightnav.dwell_frame calls `tdb_minus_tau_poly` with its default degree. The oracle is the
least-squares fit of [x, x^2] (no constant: the fit passes through the first sample) solved
exactly in rational arithmetic (fractions.Fraction normal equations) on samples that also hold
a cubic term, so that a fit of another degree gives other coefficients. Tolerances: a1 to
1e-13, a2 to 1e-11 relative (measured 3e-16 and 3e-15): the samples' own rounding, an ulp of
0.02 s (3.5e-18 s) against a range of 6e-4 s, grown for a2 by the design's conditioning.
"""

from fractions import Fraction as Fr

import numpy as np
import pytest

from flightnav.clock import tdb_minus_tau_poly


def _exact_quadratic_fit(x, y):
    s = lambda p: sum(Fr(v) ** p for v in x)                      # noqa: E731
    sxy = lambda p: sum(Fr(v) ** p * Fr(w) for v, w in zip(x, y))  # noqa: E731
    a, b, c = s(2), s(3), s(4)
    d1, d2 = sxy(1), sxy(2)
    det = a * c - b * b
    return float((c * d1 - b * d2) / det), float((a * d2 - b * d1) / det)


def test_default_fit_is_the_least_squares_quadratic():
    t = 1.0e6 + np.arange(21) * 2500.0                  # 21 cycle boundaries of a dwell (s)
    x = t - t[0]
    i = 0.02 - 1.1e-8 * x + 3e-16 * x ** 2 + 4e-20 * x ** 3
    coef = tdb_minus_tau_poly(t, i, len(t))
    want = _exact_quadratic_fit(x.tolist(), (i - i[0]).tolist())
    assert coef.shape == (2,)
    assert coef[0] == pytest.approx(want[0], rel=1e-13, abs=0.0)
    assert coef[1] == pytest.approx(want[1], rel=1e-11, abs=0.0)
    # the cubic term is large enough that the quadratic fit's a2 is far from the true 3e-16
    assert abs(want[1] - 3e-16) > 1e-17
