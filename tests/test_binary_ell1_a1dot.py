"""ELL1's A1DOT: the projected semi-major axis grows as a1(t) = A1 + A1DOT (t - TASC).

Truth: the definition of A1DOT (PINT's and Tempo2's `A1DOT`, d(a1)/dt). An ELL1 orbit with
A1DOT evaluated at an epoch t must give the same delay as the same orbit with A1DOT = 0 and A1
set to A1 + A1DOT (t - TASC); a sign slip in a1(t) moves the delay by 2 A1DOT (t - TASC) x
(the orbit's sine terms), here ~0.2 light-seconds.
"""

import numpy as np

from ephemeris.binary_models import ELL1Binary
from ephemeris.parfile import ParFile
from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import utc_to_mission

A1DOT_LS_S = 1e-9       # large on purpose: ls/s, so that the term is far above rounding


def test_a1dot_is_the_rate_of_the_projected_semi_major_axis():
    par = get_pulsar("J1012+5307").par
    t = utc_to_mission("2028-03-01T00:00:00") + np.array([0.0, 1234.5, 20000.0, 3.0e4])
    growing = ELL1Binary(par)
    growing.a1dot = A1DOT_LS_S
    tt, _, _ = growing.since_epoch(t)
    for k in range(len(tt)):
        frozen = ELL1Binary(par)
        frozen.a1 = growing.a1 + A1DOT_LS_S * float(tt[k])
        frozen.a1dot = 0.0
        want = frozen.delay(t[k:k + 1])
        got = growing.delay(t[k:k + 1])
        # delays ~ a few light-seconds; float64 rounding ~1e-15 relative
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)
    assert abs(float(tt[0])) > 1e7        # the epoch is far from TASC: the term is ~0.1 ls
