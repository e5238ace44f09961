"""The covariance analysis mapped to the B-plane epoch by epoch (`sim.analysis.lincov_bplane`).

Oracles: (1) the chained STMs against one direct propagation from each epoch to t_b (the chain's
algebra: order of the factors, which states); (2) the linear mapping d(B.T, B.R)/d state against
central differences of the B-plane of perturbed states propagated without an STM (the partials'
signs and the state layout, independent of the STM); (3) the mapped covariance at the last TCM
against `lincov_products.bplane_delivery`'s, which maps that one epoch directly, less the
execution covariance it adds.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sim.analysis import lincov_bplane as lb
from sim.analysis.arrival import _partials, _propagator
from sim.analysis.lincov import run_lincov
from sim.analysis.lincov_inputs import build_inputs
from sim.ground.guidance_load import bplane_km
from sim.scenario import schema


@pytest.fixture(scope="module")
def short_tcm():
    scn = schema.load("cruise_to_mars_tcm_idealised").replace(scenario={"days": 12.0})
    res = run_lincov(build_inputs(scn))
    return res, lb.bplane_history(res, every_days=4.0)


def _nav(res):
    cfg = res.inputs.config
    return SimpleNamespace(config=cfg, ephemeris=res.inputs.ephemeris,
                           estimate_srp=bool(cfg.filter.estimate_srp_scale))


def _to_tb(prop, x7, t0, t_b, with_stm):
    dt = t_b - t0
    st, x, phi, _ = prop.propagate(np.array(x7, float), t0, dt, with_stm=with_stm,
                                   n_steps=prop.n_steps_for(dt))
    assert st == 0
    return x.copy(), (phi.copy() if with_stm else None)


def test_chain_equals_direct_propagation(short_tcm):
    res, h = short_tcm
    assert h is not None and len(h["day"]) == 4           # every 138 cycles of 2500 s
    prop = _propagator(_nav(res))
    t_b = h["t_bplane_s"]
    step = int(round(4.0 * 86400 / (res.t_s[1] - res.t_s[0])))
    for j, k in enumerate(range(0, 4 * step, step)):
        x7 = np.concatenate([res.x_ref[k, :6], [res.x_ref[k, 8]]])
        xb, phi = _to_tb(prop, x7, float(res.t_s[k]), t_b, True)
        G = _partials(xb, t_b) @ phi[:6, :]
        P = res.P_true[k][np.ix_([0, 1, 2, 3, 4, 5, 8], [0, 1, 2, 3, 4, 5, 8])]
        C = G @ P @ G.T
        # the chain linearises along the reference in pieces: equal to a few 1e-6 (the
        # propagator's step error over one piece against the whole span)
        np.testing.assert_allclose(h["true"]["cov_km2"][j], C, rtol=1e-5, atol=1e-9)


def test_mapping_against_central_differences(short_tcm):
    res, h = short_tcm
    prop = _propagator(_nav(res))
    t_b = h["t_bplane_s"]
    k = 0
    x7 = np.concatenate([res.x_ref[k, :6], [res.x_ref[k, 8]]])
    xb, phi = _to_tb(prop, x7, float(res.t_s[k]), t_b, True)
    G = _partials(xb, t_b) @ phi[:6, :]
    # steps: 1 km, 1 mm/s, 1e-3 of SRP scale - linear to < 1e-4 relative over the cruise
    steps = np.array([1e3] * 3 + [1e-3] * 3 + [1e-3])
    G_fd = np.zeros((2, 7))
    for i in range(7):
        d = np.zeros(7)
        d[i] = steps[i]
        bp, _ = bplane_km(*np.split(_to_tb(prop, x7 + d, float(res.t_s[k]), t_b, False)[0][:6],
                                    2), t_b)
        bm, _ = bplane_km(*np.split(_to_tb(prop, x7 - d, float(res.t_s[k]), t_b, False)[0][:6],
                                    2), t_b)
        G_fd[:, i] = (bp - bm) / (2 * steps[i])
    scale = np.abs(G_fd).max(axis=0)
    np.testing.assert_allclose(G / scale, G_fd / scale, atol=2e-4)
    # and the history's covariance at day 0 is this mapping of P_true
    P = res.P_true[k][np.ix_([0, 1, 2, 3, 4, 5, 8], [0, 1, 2, 3, 4, 5, 8])]
    np.testing.assert_allclose(h["true"]["cov_km2"][0], G_fd @ P @ G_fd.T, rtol=2e-3)


def test_mapped_at_last_tcm_equals_delivery():
    """At the last TCM (its execution covariance already added) the history is the delivery
    covariance `bplane_delivery` maps directly from that epoch."""
    from sim.analysis import lincov_products as lp

    res = run_lincov(build_inputs(schema.load("cruise_to_mars_tcm_idealised")))
    burn = res.burns[-1]
    k = int(burn.k)
    h = lb.bplane_history(res, every_days=(res.t_s[k] - res.t_s[0]) / 86400.0)
    assert h is not None and abs(h["day"][1] - (burn.epoch_s - res.inputs.t0_s) / 86400) < 1e-6
    d = lp.bplane_delivery(res)
    for key in ("filter", "true"):
        np.testing.assert_allclose(h[key]["cov_km2"][1], np.array(d[key]["cov_km2"]),
                                   rtol=1e-5, atol=1e-9)
    # and it has shrunk by orders of magnitude since day 0 (the knowledge the cruise gathered)
    assert h["true"]["sigma3_major_km"][1] < 0.05 * h["true"]["sigma3_major_km"][0]


def test_no_bplane_for_a_static_scenario():
    res = run_lincov(build_inputs(schema.load("static_1au_x").replace(scenario={"days": 2.0})))
    assert lb.bplane_history(res) is None
