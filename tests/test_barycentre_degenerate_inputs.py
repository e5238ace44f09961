"""clock_to_tdb_offsets for an empty or all-zero TDB - tau polynomial and for one whose higher
coefficients are zero, and DelayPolynomial.evaluate into a given buffer.

References: the defining equation of the offsets (clock_to_tdb_offsets' docstring), to rounding: x
= dtau + a1 x + a2 x^2 + ..., dtau = (R - R_ref) 1e-9 / (1 + d); with no polynomial (or zeros) x =
dtau; with only a1 it is solved in closed form, x = dtau / (1 - a1), so [a1, 0, 0] must
give the same numbers as [a1]; `out` is filled and returned (the same values as without it).
"""

from __future__ import annotations

import numpy as np

from flightnav import barycentre as bc


def test_no_polynomial_or_zeros_leave_the_clock_offsets():
    clock = np.array([1_000, 5_000_000_000, 123_456_789_012], dtype=np.int64)
    dtau = (clock - 1_000).astype(float) * 1e-9 / (1.0 + 3e-9)
    for poly in ([], [0.0], [0.0, 0.0, 0.0]):
        x = bc.clock_to_tdb_offsets(clock, 1_000, 3e-9, poly)
        assert np.allclose(x, dtau, rtol=1e-15, atol=0), poly


def test_a_linear_polynomial_padded_with_zeros_is_the_closed_form():
    clock = np.array([0, 2_500_000_000_000, 50_000_000_000_000], dtype=np.int64)
    a1 = 1.55e-8
    lin = bc.clock_to_tdb_offsets(clock, 0, -2e-10, [a1])
    padded = bc.clock_to_tdb_offsets(clock, 0, -2e-10, [a1, 0.0, 0.0])
    dtau = clock.astype(float) * 1e-9 / (1.0 - 2e-10)
    assert np.array_equal(lin, padded)
    assert np.allclose(lin, dtau / (1.0 - a1), rtol=1e-15, atol=0)
    # a quadratic term: the defining equation holds to rounding
    q = bc.clock_to_tdb_offsets(clock, 0, -2e-10, [a1, 3e-17])
    assert np.allclose(q, dtau + a1 * q + 3e-17 * q * q, rtol=1e-15, atol=1e-12)
    assert q[-1] > lin[-1]


def test_the_delay_series_fills_the_buffer_it_is_given():
    span = 5e4
    x_nodes = bc.chebyshev_nodes(span, 9)
    r = np.array([1.5e11, 1e10, -2e9]) + np.outer(x_nodes, [3e4, -1e4, 5e3])
    sun = np.zeros((9, 3))
    n_hat = np.array([0.6, 0.0, 0.8])
    poly = bc.DelayPolynomial(span, x_nodes, r, sun, n_hat, 1.0 / 3e19)
    x = np.linspace(0.0, span, 7)
    out = np.full(7, np.nan)
    got = poly.evaluate(x, out=out)
    assert got is out and np.array_equal(out, poly.evaluate(x))
    assert np.allclose(out, bc.ssb_delay_s(np.array([1.5e11, 1e10, -2e9]) + np.outer(x, [3e4, -1e4, 5e3]),
                                           np.zeros((7, 3)), n_hat, 1.0 / 3e19), rtol=0, atol=1e-12)
