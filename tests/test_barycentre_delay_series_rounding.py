"""The dwell's SSB-delay Chebyshev series is as exact as the delay's own rounding.

A craft on a 1.3 AU circle (with a Sun wobbling 7e8 m about the SSB) seen towards a pulsar at
1 kpc: the series of degree 15 (the phase predictor's default, 16 nodes) and 23 must reproduce
`ssb_delay_s` evaluated directly at 1001 offsets over the 5e4 s dwell to 1e-12 s. The delay is
~600 s, whose double-precision spacing is 1.1e-13 s: 1e-12 s is ten ulps, while the truncation
error at these degrees is far below (the degree-3 series is 6e-10 s off: left out). A series
in a variable not mapped onto [-1, 1] loses digits (T_k grows as 3.7^k outside it).
"""

import numpy as np
import pytest

from ephemeris.constants import AU_M
from flightnav import barycentre as bc

SPAN_S = 5e4
OMEGA = 2.0 * np.pi / (365.25 * 86400.0)


def _craft_m(t):
    t = np.asarray(t)[..., None]
    return 1.3 * AU_M * np.concatenate([np.cos(OMEGA * t), np.sin(OMEGA * t),
                                        0.1 * np.sin(OMEGA * t)], axis=-1)


def _sun_m(t):
    t = np.asarray(t)
    return np.stack([7e8 * np.cos(1e-7 * t), 7e8 * np.sin(1e-7 * t), 0.0 * t], axis=-1)


@pytest.mark.parametrize("n_nodes", [16, 24])
def test_delay_series_matches_the_delay_to_ten_ulps(n_nodes):
    n_hat = np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])
    inv_d = 1.0 / 3.0857e19                                     # 1 kpc
    nodes = bc.chebyshev_nodes(SPAN_S, n_nodes)
    series = bc.DelayPolynomial(SPAN_S, nodes, _craft_m(nodes), _sun_m(nodes), n_hat, inv_d)
    x = np.linspace(0.0, SPAN_S, 1001)
    direct = bc.ssb_delay_s(_craft_m(x), _sun_m(x), n_hat, inv_d)
    assert np.max(np.abs(direct)) > 100.0
    assert np.max(np.abs(series.evaluate(x) - direct)) < 1e-12
    assert series.max_fit_error_s < 1e-12
