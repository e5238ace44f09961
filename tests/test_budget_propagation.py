"""The Equation-2 Monte Carlo: DOP scaling, linearity in r and v, 1/Tobs, seeds, input errors."""

import json

import numpy as np
import pytest

from ephemeris.constants import AU_M, C_MPS
from sim.analysis.dop import dilution_of_precision
from sim.analysis.error_budget import (MAS_RAD, BudgetInputError, PulsarTerm, catalogue_terms, propagate,
                              resolve_pulsars, tangent_basis)
from test_dop_geometry import _vectors

SET4 = ("B1937+21", "B1821-24", "J1012+5307", "J0437-4715")


def _terms(names, sigma_m=1000.0, pos_mas=0.0, tm_m=0.0):
    return [PulsarTerm(n, v, pos_mas * MAS_RAD, sigma_m, tm_m)
            for n, v in zip(names, _vectors(names))]


def test_equal_range_errors_give_pdop_and_gdop_times_sigma():
    sigma = 1000.0
    b3 = propagate(_terms(SET4[:3], sigma), 5e4, np.zeros(3), np.zeros(3), trials=40_000,
                   rng=np.random.default_rng(1))
    assert b3.total.position_m == pytest.approx(b3.pdop * sigma, rel=0.02)
    b4 = propagate(_terms(SET4, sigma), 5e4, np.zeros(3), np.zeros(3), trials=40_000,
                   rng=np.random.default_rng(2))
    combined = np.hypot(b4.total.position_m, C_MPS * b4.total.clock_offset_s)
    assert combined == pytest.approx(b4.gdop * sigma, rel=0.02)
    assert b4.gdop == pytest.approx(dilution_of_precision(_vectors(SET4), True).gdop)


def test_direction_term_is_linear_in_r_and_v_and_instrument_velocity_scales_as_one_over_tobs():
    terms = _terms(SET4[:3], 2000.0, pos_mas=5.0)
    r, v = np.array([1.0, 0.3, 0.1]) * AU_M, np.array([30e3, -5e3, 1e3])
    kw = dict(trials=20_000)
    a = propagate(terms, 5e3, r, v, rng=np.random.default_rng(3), **kw)
    b = propagate(terms, 5e4, 30 * r, 3 * v, rng=np.random.default_rng(3), **kw)
    pa, pb = a.contributions["pulsar_position"], b.contributions["pulsar_position"]
    assert pb.position_m == pytest.approx(30 * pa.position_m, rel=1e-9)      # same draws
    assert pb.velocity_mps == pytest.approx(3 * pa.velocity_mps, rel=1e-9)
    ia, ib = a.contributions["instrument"], b.contributions["instrument"]
    assert ia.position_m == pytest.approx(ib.position_m, rel=1e-9)
    assert ia.velocity_mps == pytest.approx(10 * ib.velocity_mps, rel=1e-9)
    assert ia.velocity_mps == pytest.approx(ia.position_m / 5e3, rel=0.03)


def test_single_pulsar_direction_error_is_angle_times_perpendicular_range():
    name = "B0531+21"
    n = _vectors((name,))[0]
    r = np.array([1.0, 0.0, 0.0]) * AU_M
    b = propagate(_terms((name,), 0.0, pos_mas=3.43), 5e4, r, np.zeros(3), trials=100_000,
                  rng=np.random.default_rng(4))
    r_perp = np.linalg.norm(r - (r @ n) * n)
    # two tangent-plane axes of 1-sigma 3.43 mas: the projection on r has 1-sigma angle * |r_perp|
    assert b.contributions["pulsar_position"].position_m == pytest.approx(
        3.43 * MAS_RAD * r_perp, rel=0.02)
    e1, e2 = tangent_basis(n)
    assert abs(e1 @ n) < 1e-12 and abs(e2 @ n) < 1e-12 and abs(e1 @ e2) < 1e-12


def test_totals_add_in_quadrature_and_same_seed_same_bits():
    terms = _terms(SET4, 3000.0, pos_mas=2.0, tm_m=500.0)
    r, v = np.array([5.0, 0, 0]) * AU_M, np.array([0, 30e3, 0])
    a = propagate(terms, 5e4, r, v, trials=20_000, rng=np.random.default_rng(7))
    b = propagate(terms, 5e4, r, v, trials=20_000, rng=np.random.default_rng(7))
    assert a.as_dict() == b.as_dict()
    c = a.contributions
    quad = np.sqrt(c["instrument_and_timing_model"].position_m ** 2
                   + c["pulsar_position"].position_m ** 2)
    assert c["total"].position_m == pytest.approx(quad, rel=0.02)
    assert c["instrument_and_timing_model"].position_m == pytest.approx(
        np.hypot(c["instrument"].position_m, c["timing_model"].position_m), rel=0.02)


def test_bad_requests_raise_specific_errors():
    with pytest.raises(BudgetInputError, match="one pulsar .* or at least three"):
        propagate(_terms(SET4[:2]), 5e4, np.zeros(3), np.zeros(3))
    with pytest.raises(BudgetInputError, match="at least four"):
        propagate(_terms(SET4[:3]), 5e4, np.zeros(3), np.zeros(3), estimate_clock=True)
    with pytest.raises(BudgetInputError, match="unknown pulsar.*FOO.*known pulsars: .*B1937\\+21"):
        resolve_pulsars(["B1937+21", "FOO"])


def test_catalogue_terms_use_the_timing_model_windows():
    terms = catalogue_terms(["B1937+21", "B0531+21", "J0437-4715"], 5e4, {"B1937+21": 1.0,
                            "B0531+21": 2.0, "J0437-4715": 3.0})
    from ephemeris.pulsars import load_catalogue, timing_model_error_s
    cat = load_catalogue()
    assert terms[0].timing_model_sigma_m == pytest.approx(
        C_MPS * timing_model_error_s(cat["B1937+21"], 0.25 * 365.25 * 86400))
    assert terms[1].timing_model_sigma_m == pytest.approx(
        C_MPS * timing_model_error_s(cat["B0531+21"], 3 * 86400))
    assert terms[2].position_error_rad == pytest.approx(cat["J0437-4715"].pos_err_mas * MAS_RAD)


def test_cli_budget_json_and_unknown_pulsar(capsys):
    from sim.cli import main

    rc = main(["budget", "--pulsars", ",".join(SET4), "--tobs", "5e4", "--position-au", "1,0,0",
               "--velocity-kms", "30,0,0", "--instrument", "paper", "--trials", "5000", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("pdop", "gdop", "position_km", "velocity_mps", "clock_offset_s", "clock_drift",
                "budget"):
        assert key in doc
    assert doc["gdop"] == pytest.approx(2.60, abs=0.01)
    assert set(doc["budget"]) >= {"instrument", "timing_model", "pulsar_position", "total"}
    rc = main(["budget", "--pulsars", "B1937+21,NOPE", "--tobs", "5e4", "--position-au", "1,0,0"])
    err = capsys.readouterr().err
    assert rc == 2 and "NOPE" in err and "J0437-4715" in err


def test_more_pulsars_than_unknowns_use_weighted_least_squares():
    names = SET4 + ("B0531+21",)
    sigma = 500.0
    b = propagate(_terms(names, sigma), 5e4, np.zeros(3), np.zeros(3), trials=40_000,
                  rng=np.random.default_rng(5))
    assert b.mode == "absolute_clock"
    assert b.total.position_m == pytest.approx(b.pdop * sigma, rel=0.02)
    good = propagate(_terms(names, sigma), 5e4, np.zeros(3), np.zeros(3), trials=40_000,
                     rng=np.random.default_rng(5), estimate_clock=False)
    assert good.mode == "absolute" and good.gdop is None and good.total.clock_offset_s is None
    assert good.total.position_m < b.total.position_m          # a known clock helps
    coplanar = [PulsarTerm(str(i), v, 0.0, sigma) for i, v in
                enumerate(np.array([[1.0, 0, 0], [0, 1.0, 0], [np.sqrt(0.5), np.sqrt(0.5), 0]]))]
    with pytest.raises(BudgetInputError, match="singular"):
        propagate(coplanar, 5e4, np.zeros(3), np.zeros(3))
