"""Lambert solver against a published case and two-body propagation; the default cruise."""

import json
import time

import numpy as np
import pytest

from ephemeris.constants import DAY_S, GM_SUN_M3S2
from sim.truth.lambert import LambertError, lambert


def test_lambert_curtis_example_5_2():
    # Curtis, Orbital Mechanics for Engineering Students, Example 5.2 (geocentric, 1 hour)
    v1, v2 = lambert(np.array([5000.0, 10000.0, 2100.0]) * 1e3,
                     np.array([-14600.0, 2500.0, 7000.0]) * 1e3, 3600.0, 398600e9)
    assert np.allclose(v1 / 1e3, [-5.9925, 1.9254, 3.2456], atol=1e-4)
    assert np.allclose(v2 / 1e3, [-3.3125, -4.1966, -0.38529], atol=1e-4)


@pytest.mark.parametrize("tof_days,prograde", [(100.0, True), (250.0, True), (400.0, True),
                                               (200.0, False)])
def test_lambert_arc_reaches_r2_under_two_body_propagation(tof_days, prograde):
    from scipy.integrate import solve_ivp

    mu = GM_SUN_M3S2
    r1 = np.array([1.5e11, 0.2e11, 0.05e11])
    r2 = np.array([-1.2e11, 1.9e11, -0.1e11])
    v1, v2 = lambert(r1, r2, tof_days * DAY_S, mu, prograde=prograde)

    def f(t, y):
        r = y[:3]
        return np.concatenate([y[3:], -mu * r / np.linalg.norm(r) ** 3])

    sol = solve_ivp(f, (0, tof_days * DAY_S), np.concatenate([r1, v1]), method="DOP853",
                    rtol=1e-12, atol=1e-3)
    assert np.linalg.norm(sol.y[:3, -1] - r2) < 1e3          # 1 km in 2 AU
    assert np.linalg.norm(sol.y[3:, -1] - v2) < 1e-3
    hz = np.cross(r1, v1)[2]
    assert (hz > 0) == prograde


def test_lambert_rejects_degenerate_geometry():
    with pytest.raises(LambertError):
        lambert([1e11, 0, 0], [2e11, 0, 0], 1e7, GM_SUN_M3S2)
    with pytest.raises(LambertError):
        lambert([1e11, 0, 0], [0, 1e11, 0], -5.0, GM_SUN_M3S2)


@pytest.fixture(scope="module")
def cruise():
    from sim.truth.cruise_design import default_cruise

    t0 = time.perf_counter()
    c = default_cruise()
    c.load_s = time.perf_counter() - t0
    return c


def test_default_cruise_is_a_2026_min_energy_transfer_that_reaches_mars(cruise):
    from ephemeris.timescales import utc_to_mission

    s = cruise.summary()
    assert s["departure_utc"].startswith("2026-1")              # the late-2026 window
    assert 8.0 < cruise.c3_km2s2 < 11.0                          # published 2026 minimum ~9
    assert 2.0 < cruise.vinf_arrival_kms < 4.5
    assert 150 < cruise.tof_days < 400
    assert cruise.closest_approach_km < 10_000
    assert cruise.closest_approach_km > 3_390 + 200              # above the surface
    assert float(utc_to_mission("2026-09-01").to_seconds()) < cruise.departure_s
    assert cruise.load_s < 10.0


def test_cruise_starts_at_earth_soi_exit_and_ends_at_mars_soi_entry(cruise):
    from ephemeris.planets import default_de421
    from sim.truth.cruise_design import EARTH_SOI_M, MARS_SOI_M

    de = default_de421()
    tr = cruise.trajectory
    assert tr.t_start_s == cruise.t_start_s and tr.t_end_s == cruise.t_end_s
    r0, v0 = tr.state(cruise.t_start_s)
    assert np.allclose(r0, cruise.r0_m) and np.allclose(v0, cruise.v0_mps)
    d_earth = np.linalg.norm(r0 - de.posvel("earth", cruise.t_start_s)[0])
    d_mars = np.linalg.norm(tr.state(cruise.t_end_s)[0] - de.posvel("mars", cruise.t_end_s)[0])
    assert abs(d_earth - EARTH_SOI_M) < 1e6
    assert abs(d_mars - MARS_SOI_M) < 1e3
    # receding from Earth, approaching Mars
    t = np.linspace(cruise.t_start_s, cruise.t_end_s, 200)
    dm = np.linalg.norm(tr.state(t)[0] - de.posvel("mars", t)[0], axis=-1)
    de_ = np.linalg.norm(tr.state(t)[0] - de.posvel("earth", t)[0], axis=-1)
    assert de_[1] > de_[0] and dm[-1] < dm[-2]


def test_cache_agrees_with_a_fresh_truth_propagation(cruise):
    from sim.truth.cruise_design import CACHE_PATH

    data = json.loads(CACHE_PATH.read_text())
    assert data["aim_miss_m"] < 1e3
    assert data["closest_approach_km"] == pytest.approx(cruise.closest_approach_km)


def test_cli_json_has_the_documented_keys(tmp_path, capsys):
    from sim.cli import main

    png = tmp_path / "cruise.png"
    assert main(["trajectory", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("departure_utc", "arrival_utc", "c3_km2s2", "vinf_arrival_kms", "tof_days",
                "closest_approach_km", "plot"):
        assert key in out
    assert out["closest_approach_km"] < 10_000
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_design_from_scratch_reproduces_the_cache():
    from sim.truth.cruise_design import design_cruise, load_design

    cached = load_design()
    fresh = design_cruise()
    assert abs(fresh["departure_s"] - cached["departure_s"]) < 1.0
    assert abs(fresh["t_end_s"] - cached["t_end_s"]) < 10.0
    assert np.allclose(fresh["v0_mps"], cached["v0_mps"], atol=1e-3)
    assert fresh["closest_approach_km"] == pytest.approx(cached["closest_approach_km"], abs=1.0)


def test_trajectory_command_writes_no_plot_unasked(tmp_path, monkeypatch, capsys):
    from sim.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["trajectory"]) == 0
    assert list(tmp_path.iterdir()) == []
    assert "none (--plot FILE.png)" in capsys.readouterr().out
    assert main(["trajectory", "--plot", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
