"""The onboard ephemeris builder's Chebyshev fit and evaluation against numpy.polynomial.

Truth: numpy.polynomial.chebyshev (independent implementation): chebpts1 (the Chebyshev-Gauss
nodes), poly2cheb (a polynomial's exact Chebyshev series), chebval and chebder. A stand-in
kernel returns, for each axis, a known polynomial of the segment's normalised time x in [-1, 1]
(the builder's jd1 is the segment midpoint, jd2 = x * half a segment); interpolation at degree+1
nodes reproduces a polynomial of that degree exactly, so the coefficients must be poly2cheb's.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from ephemeris import build_onboard as bo

SEG_DAYS = 16.0
DEGREE = 6
# power-series coefficients (lowest first) of x for each of the three axes, metres
POWERS = np.array([[1.0e9, -3.0e7, 2.0e5, 0.0, 4.0e3, -1.0e2, 7.0],
                   [-5.0e8, 1.0e6, 0.0, -2.5e4, 0.0, 3.0e2, 0.0],
                   [2.0e7, 0.0, 0.0, 0.0, 1.0e3, 0.0, -9.0]])


class PolynomialKernel:
    """position_m of the builder's kernel: the POWERS polynomials of each segment's x."""

    def position_m(self, series, jd1, jd2):
        x = np.asarray(jd2) / (0.5 * SEG_DAYS)
        return np.array([np.polynomial.polynomial.polyval(x, p) for p in POWERS])


def test_nodes_are_numpys_chebyshev_gauss_points():
    x, tjk = bo._nodes(DEGREE)
    assert np.allclose(np.sort(x), C.chebpts1(DEGREE + 1), rtol=0, atol=1e-15)
    for j in range(DEGREE + 1):
        assert np.allclose(tjk[j], C.chebval(x, np.eye(DEGREE + 1)[j]), rtol=0, atol=1e-14)


@pytest.mark.parametrize("exact", [True, False])
def test_fit_of_a_polynomial_is_its_exact_chebyshev_series(exact):
    coef = bo.fit_segments(PolynomialKernel(), "sun", SEG_DAYS, DEGREE, [0, 3, 17], exact=exact)
    assert coef.shape == (3, 3, DEGREE + 1)
    want = np.zeros((3, DEGREE + 1))
    for axis, p in enumerate(POWERS):
        c = C.poly2cheb(p)                   # trailing zeros trimmed
        want[axis, :len(c)] = c
    for seg in coef:
        # rounding of 1e9 m values summed over 7 nodes: ~1e9 * 2.2e-16 * 7 * a few = 1e-6 m
        assert np.allclose(seg, want, rtol=0, atol=1e-5)


def test_evaluation_is_chebval_and_its_derivative():
    rng = np.random.default_rng(7)
    coef = rng.normal(size=(5, 3, DEGREE + 1))
    x = np.array([-1.0, -0.3, 0.0, 0.77, 1.0])
    seg_len_s = SEG_DAYS * 86400.0
    r, v = bo.chebyshev_posvel(coef, x, seg_len_s)
    for i in range(5):
        for axis in range(3):
            c = coef[i, axis]
            assert r[i, axis] == pytest.approx(C.chebval(x[i], c), rel=1e-13, abs=1e-13)
            # d/dt = d/dx * dx/dt, x = (t - mid) / (seg_len / 2)
            assert v[i, axis] == pytest.approx(C.chebval(x[i], C.chebder(c)) * 2.0 / seg_len_s,
                                               rel=1e-12, abs=1e-18)


def test_a_constant_and_a_line_evaluate_too():
    # degree 0 and 1: the recurrences' first terms
    r, v = bo.chebyshev_posvel(np.full((1, 3, 1), 2.5), np.array([0.4]), 10.0)
    assert np.all(r == 2.5) and np.all(v == 0.0)
    r, v = bo.chebyshev_posvel(np.tile([1.0, 3.0], (1, 3, 1)), np.array([0.5]), 10.0)
    assert np.allclose(r, 2.5) and np.allclose(v, 3.0 * 2.0 / 10.0)


def test_segment_count_covers_the_window():
    for days in (8.0, 16.0, 32.0, 7.0):
        n = bo.segment_count(days)
        assert bo.GRID_ORIGIN_JD + n * days >= bo.WINDOW_END_JD
        assert bo.GRID_ORIGIN_JD + (n - 1) * days < bo.WINDOW_END_JD
