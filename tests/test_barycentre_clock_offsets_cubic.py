"""Clock readings to TDB offsets with a cubic TDB - tau polynomial solve x = dtau + P(x).

`clock_to_tdb_offsets` takes any number of coefficients [a1, a2, a3, ...]. The oracle is the
defining equation x = dtau + a1 x + a2 x^2 + a3 x^3 (dtau the drift-corrected clock interval)
solved per event by scipy's brentq (xtol 1e-15 s, rtol 1e-15): the offsets must agree to two
ulps of x (7e-12 s at 5e4 s), the rounding of a float offset after two fixed-point passes. The
a3 term is made large (1e-22 / s^2: 1.25e-8 s at the dwell's end) so that every
coefficient matters at the tolerance.
"""

import numpy as np
from scipy.optimize import brentq

from flightnav.barycentre import clock_to_tdb_offsets


def test_cubic_polynomial_offsets_solve_the_defining_equation():
    a = [1.5e-8, 3e-16, 1e-22]
    drift = 2e-9
    ref_ns = 7_000_000_000_000
    clock_ns = ref_ns + np.array([0, 1, 10**9, 12_345 * 10**9 + 678, 50_000 * 10**9], np.int64)
    got = clock_to_tdb_offsets(clock_ns, ref_ns, drift, a)
    for x_got, c in zip(got, clock_ns):
        dtau = (int(c) - ref_ns) * 1e-9 / (1.0 + drift)
        want = brentq(lambda x: dtau + a[0] * x + a[1] * x**2 + a[2] * x**3 - x,
                      dtau - 1.0, dtau + 1.0, xtol=1e-15, rtol=1e-15)
        assert abs(x_got - want) <= 2.0 * np.spacing(abs(want)) + 1e-15, (x_got, want)
