"""The paper's Table 1 from `sim.analysis.toa_statistics` (what `xnav toa` prints).

The effective fluxes in sim/data/xray_inputs.toml were inferred from ONE column, the analytic
focusing one (5e3 s), except J0437-4715's, which are literature values (nothing from the paper).
These tests compare with the OTHER columns: analytic collimated (within a factor 1.5) and
simulated focusing at 5e3 s and 5e4 s (within a factor 2, and only where the flight code accepts
at least half of the dwells - a range error over a handful of lucky detections is no
measurement); and, for J0437-4715, with the analytic focusing column too.

Known deviations are strict xfails with their reason, so that they are visible and a change
that fixes one is noticed.
"""

import math
import tomllib

import pytest

from ephemeris.pulsars import get_pulsar
from sim.analysis.toa_statistics import analytic_range_error_km, simulate_toa
from sim.truth.xray_sources import INPUTS_PATH, load_xray_inputs

INPUTS = load_xray_inputs()

COLLIMATED_XFAIL = {
    "B1937+21": "paper needs ~0.4 ph/cm2/s of collimator background here",
    "B1821-24": "paper needs ~0.2 ph/cm2/s of collimator background here",
    "J0218+4232": "paper needs ~0.1 ph/cm2/s of collimator background here",
    "J0437-4715": "ours 193 km vs 670: as for the other MSPs, more collimator background in the paper",
    "B0540-69": "paper needs less background than the CXB in 1 deg2",
    "J1012+5307": "paper needs ~0.04 ph/cm2/s of collimator background here",
}
SIM_XFAIL = {
    ("B1937+21", 5e3): "our two-peak template gives 1.0 km (the Fisher bound); paper 4.4",
    ("B1937+21", 5e4): "our two-peak template gives 0.35 km (the Fisher bound); paper 1.2",
    ("B1821-24", 5e3): "2 source photons per dwell from the AF-inferred flux: not detected",
    ("J1012+5307", 5e3): "0.4 source photons per dwell: not detected",
    ("J1012+5307", 5e4): "3 source photons per dwell: not detected",
}


def test_inputs_come_from_the_analytic_focusing_column_only():
    with open(INPUTS_PATH, "rb") as fh:
        cols = tomllib.load(fh)["columns"]
    assert cols["inferred_from"] == "analytic_focusing"
    assert "analytic_focusing" not in cols["compared_with"]
    inferred = [n for n, rec in INPUTS.items() if rec["source"].startswith("T1-AF")]
    assert sorted(set(INPUTS) - set(inferred)) == ["J0437-4715"]
    for name in inferred:
        got = analytic_range_error_km(get_pulsar(name), 5e3, "focusing")
        assert got == pytest.approx(INPUTS[name]["paper_af_km"], rel=2e-3), name


def test_literature_inputs_predict_the_analytic_focusing_column():
    """J0437-4715's inputs are not from the paper, so its analytic focusing cell is a test."""
    got = analytic_range_error_km(get_pulsar("J0437-4715"), 5e3, "focusing")
    ratio = got / INPUTS["J0437-4715"]["paper_af_km"]
    assert 1 / 1.5 <= ratio <= 1.5, f"{got:.3g} km vs paper {INPUTS['J0437-4715']['paper_af_km']}"


@pytest.mark.parametrize("name", list(INPUTS))
def test_analytic_collimated_column_within_factor_1p5(name, request):
    if name in COLLIMATED_XFAIL:
        request.applymarker(pytest.mark.xfail(strict=True, reason=COLLIMATED_XFAIL[name]))
    got = analytic_range_error_km(get_pulsar(name), 5e3, "collimated")
    ratio = got / INPUTS[name]["paper_ac_km"]
    assert 1 / 1.5 <= ratio <= 1.5, f"{name}: {got:.3g} km vs paper {INPUTS[name]['paper_ac_km']}"


CASES = [(n, t) for n in ("B1937+21", "B0531+21", "B1821-24", "J0437-4715", "J1012+5307")
         for t in (5e3, 5e4)]


@pytest.mark.parametrize("name,tobs", CASES)
def test_simulated_focusing_columns_within_factor_2(name, tobs, request):
    if (name, tobs) in SIM_XFAIL:
        request.applymarker(pytest.mark.xfail(strict=True, reason=SIM_XFAIL[(name, tobs)]))
    res = simulate_toa(name, tobs, 200, instrument="focusing", seed=2026)
    key = "paper_sim5e3_km" if tobs == 5e3 else "paper_sim5e4_km"
    paper = INPUTS[name][key]
    assert res["detection_rate"] >= 0.5, f"{name}: detection rate {res['detection_rate']}"
    got = res["range_error_km_simulated"]
    assert 0.5 <= got / paper <= 2.0, f"{name} {tobs:g} s: {got:.3g} km vs paper {paper}"
    # the simulated spread is consistent with the flight code's own Fisher sigma
    assert 0.6 < got / res["range_error_km_fisher"] < 1.6
    assert math.isfinite(res["bias_km"]) and abs(res["bias_km"]) < 0.3 * got
