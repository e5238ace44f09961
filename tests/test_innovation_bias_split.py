"""The innovation-bias benchmark's split helpers: time bins, the paired difference, `--set`.

Hand-made rows with known innovations (the expected means are worked out by hand below, not by
our code); the closed-loop figures themselves are in docs/physics.md section 12.
"""

import importlib.util
from pathlib import Path

import pytest

from flightnav.status import MeasCode
from sim.scenario import schema as scenario

_spec = importlib.util.spec_from_file_location(
    "bench_innovation_bias",
    Path(__file__).resolve().parents[1] / "benchmarks" / "innovation_bias.py")
ib = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ib)


def _row(seed, day, innov_m, pulsar="B1937+21", code=MeasCode.ACCEPTED):
    """A dwell with S = 100 m whose parts are all in the TOA error (z_true = model = H e = 0)."""
    return {"pulsar": pulsar, "code": code, "day": day, "z_m": innov_m, "innov_m": innov_m,
            "s_m": 100.0, "r_m": 90.0, "sigma_toa_m": 90.0, "z_true_m": 0.0, "model_m": 0.0,
            "prior_nav_m": 0.0, "prior_dir_m": 0.0, "theta_spread_m": 0.0, "n_events": 100,
            "seed": seed}


def test_bins_split_by_mid_dwell_day_and_leave_out_gated_dwells():
    rows = [_row(1, 2.0, 10.0), _row(1, 5.0, 30.0), _row(2, 12.0, -20.0),
            _row(2, 15.0, 500.0, code=MeasCode.GATE)]
    out = ib.report_bins(rows, [0, 10, 20])
    assert out["0-10"]["pooled"]["u"]["mean"] == pytest.approx(0.2)      # (0.1 + 0.3) / 2
    assert out["0-10"]["pooled"]["u"]["n"] == 2
    assert out["10-20"]["pooled"]["u"]["n"] == 1                          # the gated one is out
    assert out["10-20"]["B1937+21"]["toa"]["mean"] == pytest.approx(-0.2)


def test_bins_refuse_rows_without_a_day():
    row = _row(1, 2.0, 10.0)
    del row["day"]
    with pytest.raises(KeyError, match="day"):
        ib.report_bins([row], [0, 10])


def test_paired_difference_matches_dwells_and_averages_per_seed():
    base = [_row(1, 1.0, 0.0), _row(1, 2.0, 0.0), _row(2, 1.0, 0.0), _row(3, 9.0, 0.0)]
    # seed 1: +0.5 and +0.1 sigma (mean +0.3); seed 2: +0.5; seed 3's dwell has no partner
    changed = [_row(1, 1.0, 50.0), _row(1, 2.0, 10.0), _row(2, 1.0, 50.0), _row(3, 9.5, 0.0)]
    out = ib.report_paired(changed, base, [0, 10])
    assert out["matched"] == 3 and out["unmatched"] == 2
    u = out["0-10"]["pooled"]["u"]
    assert u["n"] == 2 and u["mean"] == pytest.approx(0.4)                # (0.3 + 0.5) / 2
    assert out["0-10"]["pooled"]["prior"]["mean"] == pytest.approx(0.0)


def test_paired_difference_refuses_rows_of_other_seeds():
    with pytest.raises(ValueError, match="no dwell matches"):
        ib.report_paired([_row(1, 1.0, 0.0)], [_row(2, 1.0, 0.0)], [0, 10])


def test_set_changes_one_scenario_value_and_refuses_a_malformed_item():
    scn = scenario.load_default()
    assert ib.with_settings(scn, ["truth.cr=1.2"]).truth.cr == 1.2
    assert ib.with_settings(scn, ["filter.proper_motion = false"]).filter.proper_motion is False
    with pytest.raises(ValueError, match="SECTION.KEY=VALUE"):
        ib.with_settings(scn, ["cr=1.2"])
