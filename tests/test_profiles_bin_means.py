"""Pulse-profile bin means (`PulseProfile.sample`) against adaptive quadrature of the profile.

Truth: scipy.integrate.quad of the profile's analytic form over each bin, divided by the bin
width. The sub-bin midpoints of `sample` are a quadrature of that integral with an error of
order f'' h^2 / 24 (h = 1/64 bin), below the tolerance; sub-bins shifted by one (an edge
slip) move every mean by ~f' x (bin width / 64), far above it for a sharp profile.
"""

import numpy as np
import pytest
from scipy.integrate import quad

from ephemeris.pulsars import get_pulsar


@pytest.mark.parametrize("name, n_bins", [("B1937+21", 32), ("B0531+21", 64)])
def test_bin_means_equal_the_integral_over_each_bin(name, n_bins):
    prof = get_pulsar(name).profile
    got = prof.sample(n_bins)

    def f(x):
        return float(prof._exact(np.array([x % 1.0]), 0)[0])

    want = np.array([quad(f, k / n_bins, (k + 1) / n_bins, epsabs=1e-12, epsrel=1e-10,
                          limit=200)[0] * n_bins for k in range(n_bins)])
    # midpoint rule, 64 points per bin: error h^2 f'' / 24 with h = 1/64 bin; on B1937+21's
    # narrow peaks (32 bins) that is up to 3e-3 of a flank bin, so 1e-2 relative; a one-sub-bin
    # slip of the points moves the flank bins by ~f' h: 2.5 % (Crab) to 29 % (B1937+21)
    np.testing.assert_allclose(got, want, rtol=1e-2, atol=1e-4 * want.max())
    assert got.sum() == pytest.approx(n_bins, rel=1e-9)
