"""TimingModelManager.submit's guards, each bad field of an upload alone, beside a good upload.

Reference: `submit`'s docstring ("returns an UPLINK_* code") and TimingModelUpload's documented
fields: a window valid_from < valid_until of finite epochs and a model (else INVALID_WINDOW);
a stated covariance checked by `flightnav.upload_covariance` with the model's F0 > 0, since
sigma_s = sqrt(g'Cg) / F0 (module docstring of upload_covariance), else BAD_COVARIANCE.
"""

import math
import types

import numpy as np
import pytest

from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.config import TimingConfig
from flightnav.status import UplinkCode
from flightnav.timing_manager import TimingModelManager

T0 = 8.6e8
COV = np.diag([1e-6, 1e-18, 1e-30])


def _mgr():
    return TimingModelManager(("B1937+21", "B0531+21"), ("ms", "fd"), TimingConfig(),
                              lambda i, age: 1e-7)


def _t(s):
    return MissionTime.from_seconds(s)


class _Model:
    def __init__(self, f0):
        self.f0_hz = f0


def _fields():
    return dict(pulsar="B1937+21", model=_Model(641.9), fit_epoch=_t(T0), valid_from=_t(T0 + 10),
                valid_until=_t(T0 + 1e6))


def _not_finite():
    return types.SimpleNamespace(to_seconds=lambda: math.nan)


@pytest.mark.parametrize("case", ["fit_nan", "from_nan", "until_inf", "until_equal", "until_before",
                                  "model_none", "epoch_not_a_time"])
def test_each_bad_window_field_alone_is_invalid_window(case):
    f = _fields()
    if case == "fit_nan":
        f["fit_epoch"] = _not_finite()
    elif case == "from_nan":
        f["valid_from"] = _not_finite()
    elif case == "until_inf":
        f["valid_until"] = types.SimpleNamespace(to_seconds=lambda: math.inf)
    elif case == "until_equal":
        f["valid_until"] = _t(T0 + 10)
    elif case == "until_before":
        f["valid_until"] = _t(T0 + 9)
    elif case == "model_none":
        f["model"] = None
    else:
        f["valid_from"] = T0 + 10.0                 # a float, not a MissionTime
    assert _mgr().submit(itf.TimingModelUpload(**f)) == UplinkCode.INVALID_WINDOW


@pytest.mark.parametrize("case", ["cov_nan", "q_negative", "f0_zero", "f0_nan", "f0_missing"])
def test_each_bad_covariance_field_alone_is_bad_covariance(case):
    f = _fields()
    f["covariance"], f["red_noise_q"] = COV.copy(), 0.0
    if case == "cov_nan":
        f["covariance"][1, 1] = np.nan
    elif case == "q_negative":
        f["red_noise_q"] = -1e-30
    elif case == "f0_zero":
        f["model"] = _Model(0.0)
    elif case == "f0_nan":
        f["model"] = _Model(math.nan)
    else:
        f["model"] = object()
    assert _mgr().submit(itf.TimingModelUpload(**f)) == UplinkCode.BAD_COVARIANCE


@pytest.mark.parametrize("stated", [False, True])
def test_good_upload_is_accepted(stated):
    f = _fields()
    if stated:
        f["covariance"], f["red_noise_q"] = COV.copy(), 0.0
    f["valid_until"] = _t(T0 + 10 + 1e-3)           # just after valid_from
    assert _mgr().submit(itf.TimingModelUpload(**f)) == UplinkCode.OK
