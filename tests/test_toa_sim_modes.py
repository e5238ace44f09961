"""simulate_toa and `xnav toa`: binned mode equivalent to the full event chain; CLI contract."""

import json

import pytest

from sim.cli import main as xnav_main
from sim.analysis.toa_statistics import simulate_toa

KEYS = {"pulsar", "tobs_s", "trials", "source_counts_mean", "background_counts_mean",
        "range_error_km_simulated", "bias_km", "range_error_km_fisher",
        "range_error_km_analytic", "detection_rate"}


def test_binned_mode_is_statistically_equivalent_to_events():
    """Crab, 5e3 s: 40k events per dwell; the two modes' spreads agree (chi-square width of a
    150-trial variance estimate is about 12 %)."""
    ev = simulate_toa("B0531+21", 5e3, 150, seed=11, mode="events")
    bi = simulate_toa("B0531+21", 5e3, 150, seed=12, mode="binned")
    assert ev["mode"] == "events" and bi["mode"] == "binned"
    assert ev["source_counts_mean"] == pytest.approx(bi["source_counts_mean"], rel=0.01)
    assert ev["background_counts_mean"] == pytest.approx(bi["background_counts_mean"], rel=0.01)
    assert ev["range_error_km_rms"] == pytest.approx(bi["range_error_km_rms"], rel=0.3)
    for r in (ev, bi):
        assert r["range_error_km_rms"] == pytest.approx(r["range_error_km_fisher"], rel=0.25)
        assert abs(r["bias_km"]) < 4 * r["range_error_km_rms"] / 150 ** 0.5


def test_collimated_is_worse_than_focusing_for_an_msp():
    f = simulate_toa("B1821-24", 5e4, 30, instrument="focusing", seed=1)
    c = simulate_toa("B1821-24", 5e4, 30, instrument="collimated", seed=1)
    assert c["background_counts_mean"] > 50 * f["background_counts_mean"]
    assert c["range_error_km_analytic"] > 5 * f["range_error_km_analytic"]


def test_cli_json_contract(capsys):
    rc = xnav_main(["toa", "--pulsar", "B1937+21", "--tobs", "5e4", "--trials", "20",
                    "--seed", "3", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert out["pulsar"] == "B1937+21" and out["trials"] == 20 and out["tobs_s"] == 5e4
    again = simulate_toa("B1937+21", 5e4, 20, seed=3)
    assert again["range_error_km_simulated"] == out["range_error_km_simulated"]   # seeded


def test_cli_bad_arguments(capsys):
    assert xnav_main(["toa", "--pulsar", "B1937+21", "--tobs", "-5", "--trials", "2"]) == 2
    assert "--tobs" in capsys.readouterr().err
    assert xnav_main(["toa", "--pulsar", "NOPE", "--tobs", "5", "--trials", "2"]) == 2
    assert "unknown pulsar" in capsys.readouterr().err
