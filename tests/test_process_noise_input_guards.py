"""`ProcessNoise`'s constructor guards, each bad argument alone, next to the accepted bounds.

Reference: the constructor's documented ranges (q_m2s3 finite and >= 0, srp_scale_psd_1_s
>= 0, clock coefficients >= 0: spectral densities and Allan coefficients are non-negative) and
its ValueError messages. Zero is the boundary of each and is accepted.
"""

import math

import numpy as np
import pytest

from flightnav.process_noise import ProcessNoise


@pytest.mark.parametrize("kwargs, words", [
    ({"q_m2s3": math.nan}, "q_m2s3"), ({"q_m2s3": math.inf}, "q_m2s3"),
    ({"q_m2s3": -1e-30}, "q_m2s3"),
    ({"q_m2s3": 1e-12, "srp_scale_psd_1_s": -1e-30}, "srp_scale_psd_1_s"),
    ({"q_m2s3": 1e-12, "srp_scale_psd_1_s": math.nan}, "srp_scale_psd_1_s"),
    ({"q_m2s3": 1e-12, "clock": (-1e-30, 0.0)}, "clock coefficients"),
    ({"q_m2s3": 1e-12, "clock": (0.0, -1e-30)}, "clock coefficients"),
    ({"q_m2s3": 1e-12, "clock": (math.nan, 1e-24)}, "clock coefficients"),
    ({"q_m2s3": 1e-12, "clock": (1e-24, math.nan)}, "clock coefficients"),
])
def test_each_bad_argument_alone_is_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        ProcessNoise(**kwargs)


@pytest.mark.parametrize("kwargs", [
    {"q_m2s3": 0.0}, {"q_m2s3": 0.0, "srp_scale_psd_1_s": 0.0},
    {"q_m2s3": 0.0, "clock": (0.0, 0.0)}, {"q_m2s3": 1e-12, "clock": (1e-22, 0.0)},
    {"q_m2s3": 1e-12, "clock": (0.0, 1e-26)},
])
def test_zero_on_each_bound_is_accepted(kwargs):
    pn = ProcessNoise(**kwargs)
    Q = np.asarray(pn(60.0))
    assert np.all(np.isfinite(Q)) and np.allclose(Q, Q.T)
    if kwargs["q_m2s3"] == 0.0 and not any(kwargs.get("clock", (0.0, 0.0))):
        assert not np.any(Q)          # every density zero: no process noise at all
