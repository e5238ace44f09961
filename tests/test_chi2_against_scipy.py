"""flightnav.chi2 against scipy.stats.chi2 (its tail, density and quantile), and its refusals.

tests/test_flight_house.py checks the quantile too, but that file reads the source text and is
left out of the mutation runs (pyproject [tool.mutmut]): these checks are the ones mutation
testing sees. References: scipy.stats.chi2.sf / pdf / ppf; the module docstring's closed forms
(Q(0) = 1; k = 2: Q = exp(-x/2)); tolerances 1e-13 relative for the tail and density (sums of a
few terms of order 1), 1e-12 for the quantile (the module's stated agreement is about 1e-15;
1e-12 leaves room for scipy's own rounding far in the tail) plus, for small p, the effect of
rounding 1 - p (the quantile solves the tail equation Q(x) = 1 - p: 2^-52 / pdf(x)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2 as ref

from flightnav import chi2

KS = range(1, 13)


@pytest.mark.parametrize("k", KS)
def test_the_upper_tail_and_density_are_scipys(k):
    xs = np.concatenate([np.geomspace(1e-6, 200.0, 60), [0.5, 1.0, k, 2.0 * k]])
    for x in xs:
        want = ref.sf(x, k)
        if want > 1e-250:
            assert abs(chi2.upper_tail(float(x), k) / want - 1.0) < 1e-13, (x, k)
        assert abs(chi2.density(float(x), k) / ref.pdf(x, k) - 1.0) < 1e-13, (x, k)
    for x in (0.0, -1.0, -1e300):
        assert chi2.upper_tail(x, k) == 1.0
    if k == 2:
        assert chi2.upper_tail(3.0, 2) == pytest.approx(math.exp(-1.5), rel=1e-15)


@pytest.mark.parametrize("k", KS)
def test_the_quantile_is_scipys_and_inverts_the_tail(k):
    for p in (1e-6, 0.01, 0.1, 0.5, 0.6827, 0.9, 0.99, 0.997, 0.9999, 1.0 - 1e-9, 1.0 - 1e-12):
        x, want = chi2.quantile(p, k), ref.ppf(p, k)
        # the quantile solves Q(x) = 1 - p: the rounding of 1 - p (at most 2^-53) moves it by
        # that over the density, which dominates for small p
        assert abs(x - want) <= 1e-12 * want + 2.0 ** -52 / ref.pdf(want, k), (p, k)
        # the tail at the quantile is 1 - p (relative to the tail: exact 1 - p near p = 1)
        assert abs(chi2.upper_tail(x, k) / (1.0 - p) - 1.0) < 1e-11, (p, k)
    qs = [chi2.quantile(p, k) for p in (0.1, 0.5, 0.9, 0.99)]
    assert qs == sorted(qs) and len(set(qs)) == 4
    assert chi2.quantile(0.5, float(k)) == chi2.quantile(0.5, k)   # an integral float is k


def test_bad_arguments_are_refused_naming_them():
    for p, k in ((0.0, 1), (1.0, 1), (-0.1, 3), (1.5, 3), (float("nan"), 2), (0.5, 0),
                 (0.5, -2), (0.5, 1.5), (0.5, 2.000001)):
        with pytest.raises(ValueError, match=rf"need 0 < p < 1 and integer k >= 1, got p={p}, k={k}"):
            chi2.quantile(p, k)
