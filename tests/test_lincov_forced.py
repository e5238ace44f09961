"""The world's constant acceleration as a consider parameter of the covariance analysis, and the
refusal of unannounced burns.

Oracle for the bias: with no timing model uplinked (the first upload after the run) no dwell is
accepted, so the true error's mean is the free fall of the bias, r = b t^2 / 2, v = b t (Newton;
the gravity gradient near the Earth changes it by ~1e-3 over a day), and its share of the true
covariance is that mean's outer product.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.analysis import lincov_products as lp
from sim.analysis.lincov import run_lincov
from sim.analysis.lincov_inputs import LincovInputError, build_inputs
from sim.scenario import schema

BIAS = (3e-10, -2e-10, 1e-10)


def test_bias_before_any_update_is_free_fall():
    scn = schema.load_default().replace(scenario={"days": 1.0}, uploads={"first_upload_day": 5.0},
                                        truth={"unmodelled_accel_bias_mps2": list(BIAS)})
    res = run_lincov(build_inputs(scn))
    assert not any(d.code == 1 for d in res.dwells)          # no update yet
    idx = dict(res.consider_groups)["constant acceleration"]
    t = res.t_s[-1] - res.t_s[0]
    b = np.array(BIAS)
    S = res.S_nav[-1][:, idx]                                  # de / d(bias direction)
    C = res.consider_cov[np.ix_(idx, idx)]
    share = S @ C @ S.T
    want_r, want_v = 0.5 * b * t * t, b * t
    np.testing.assert_allclose(share[:3, :3], np.outer(want_r, want_r), rtol=3e-3,
                               atol=3e-3 * want_r @ want_r)
    np.testing.assert_allclose(share[3:6, 3:6], np.outer(want_v, want_v), rtol=3e-3,
                               atol=3e-3 * want_v @ want_v)


def test_bias_raises_the_true_error_and_warns_when_the_gate_would_act():
    base = schema.load_default().replace(scenario={"days": 120.0})
    plain = lp.summary(run_lincov(build_inputs(base)))
    small = lp.summary(run_lincov(build_inputs(base.replace(
        truth={"unmodelled_accel_bias_mps2": [1e-11, 0.0, 0.0]}))))
    large = lp.summary(run_lincov(build_inputs(base.replace(
        truth={"unmodelled_accel_bias_mps2": [1e-9, 1e-9, 0.0]}))))
    assert "constant acceleration" not in plain["error_budget_final"]
    assert small["pos_sigma_true_km_rms_after_day30"] > plain["pos_sigma_true_km_rms_after_day30"]
    # the filter's own covariance does not know the bias (the Gaussian TOA model, the default;
    # with `toa_model="estimator"` the gate acts on the true innovation and moves it by ~6e-10)
    assert small["pos_sigma_filter_km_rms_after_day30"] == pytest.approx(
        plain["pos_sigma_filter_km_rms_after_day30"], rel=1e-12)
    assert large["filter_optimism_ratio_max"] > lp.OPTIMISM_LINEAR_LIMIT
    assert "warning" in lp.format_summary(large)
    assert "warning" not in lp.format_summary(plain)


def test_unannounced_burns_are_refused_by_name():
    scn = schema.load_default().replace(
        truth={"manoeuvres": [{"day": 10.0, "dv_mps": [0.05, 0.0, 0.0]}]})
    with pytest.raises(LincovInputError, match="truth.manoeuvres"):
        build_inputs(scn)
