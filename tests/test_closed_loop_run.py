"""`xnav run` end to end on the short scenario: outputs, summary contract, physics sanity."""

import json

import numpy as np
import pytest

from sim.loop import closed_loop

from sim.scenario import schema as scenario
from sim.cli import main

SUMMARY_KEYS = {"scenario", "seed", "days", "measurements_accepted", "measurements_rejected",
                "pos_err_rms_km", "pos_err_max_km", "vel_err_rms_mps", "clock_err_rms_us",
                "nees_mean", "nees_dof", "nis_mean", "wall_s", "cycle_cpu_us_p99"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    rc = main(["run", "short_consistency", "--days", "4", "--seed", "3", "--out", str(out),
               "--quiet"])
    assert rc == 0
    return out


def test_outputs_and_summary(short_run):
    for f in ("summary.json", "timeline.csv", "truth_errors.csv", "position_error.png",
              "velocity_error.png", "clock_error.png", "nis.png"):
        assert (short_run / f).stat().st_size > 0, f
    s = json.loads((short_run / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert s["scenario"] == "short_consistency" and s["seed"] == 3 and s["days"] == 4.0
    assert isinstance(s["measurements_rejected"], dict)
    # one accepted TOA per 2e4 s dwell, back to back for 4 days
    assert s["measurements_accepted"] >= 15
    assert s["nees_dof"] == 9
    assert 0 < s["pos_err_rms_km"] <= s["pos_err_max_km"]


def test_timeline_rows_are_flight_outputs(short_run):
    lines = (short_run / "timeline.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["cycle", "t_sec", "t_frac"]
    assert not any("err" in h or "true" in h for h in header)   # no truth in the timeline
    rows = [dict(zip(header, ln.split(","))) for ln in lines[1:]]
    reasons = {r["meas_reason"] for r in rows}
    assert "accepted" in reasons


def test_measurements_shrink_the_covariance():
    """Physics: the position 1-sigma along the pulsar falls at every accepted TOA, and after
    two days of one pulsar it is far below its a priori (30 km)."""
    scn = scenario.load("short_consistency").replace(scenario={"days": 2.0})
    res = closed_loop.simulate(scn)
    rec = res.records
    n_hat = res.world.pulsars["B1937+21"].unit_vector_icrf
    along = np.sqrt(np.einsum("i,kij,j->k", n_hat, rec["P"][:, 0:3, 0:3], n_hat))
    acc = np.flatnonzero(rec["meas_code"] == 1)
    assert acc.size >= 5
    for k in acc:
        assert along[k] < along[k - 1]
    assert along[-1] < 0.2 * 30e3


def test_invalid_scenario_file_is_a_clear_cli_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nextends = "defaults"\nname = "b"\ndays = 2.0\n[trajectory]\nkind = "static"\n'
                   '[schedule]\ndwell_sec = 100.0\n')
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "schedule.dwell_sec" in err


@pytest.mark.parametrize("name", ["static_1au_x", "static_1au_y", "static_30au_x",
                                  "static_30au_y"])
def test_static_cases_run_and_start_where_the_paper_puts_them(name):
    from ephemeris.constants import AU_M
    from ephemeris.frames import ecliptic_to_icrf

    scn = scenario.load(name).replace(scenario={"days": 1.5})
    res = closed_loop.simulate(scn)
    r0, v0 = res.world.trajectory.state(res.world.t0_s)
    want_r = ecliptic_to_icrf(np.array(scn.trajectory.position_au) * AU_M)
    assert np.linalg.norm(r0 - want_r) < 1.0
    assert np.linalg.norm(v0 - ecliptic_to_icrf(np.array(scn.trajectory.velocity_kms) * 1e3)) < 1e-6
    assert res.summary["measurements_accepted"] >= 1        # B1937+21 in the first dwell
    assert np.all(np.isfinite(res.nees))


def test_nis_outside_its_interval_is_flagged_both_ways():
    # the interval is scipy's chi-square quantiles of the mean of n chi2(1) (independent source)
    from scipy.stats import chi2

    from sim.analysis.summary import nis_verdict

    n = 400
    lo, hi = chi2.ppf([0.025, 0.975], n) / n
    assert nis_verdict(0.5 * (lo + hi), (lo, hi)) == "inside"
    assert nis_verdict(lo * 0.99, (lo, hi)) == "below"
    assert nis_verdict(hi * 1.01, (lo, hi)) == "above"
    assert nis_verdict(float("nan"), None) == "none"
