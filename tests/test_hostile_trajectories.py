"""Hostile inputs, trajectories: an OEM file whose states no craft can have, or a start that
falls into the Sun, is refused in one line, not flown (the review measured 5e10 km RMS for
400,000 km/s states, 65,100 km RMS for INTERPOLATION_DEGREE = 0, minutes then a traceback for a
start at the SSB).

Truth: a circular heliocentric orbit of 1.5 AU radius about the SSB, written by hand from
Kepler's law (v = sqrt(GM_sun / r), r(t) = R (cos wt, sin wt, 0), v = dr/dt), which is one
trajectory to far below the check's tolerance; each hostile file breaks one thing of it. The
speed bound comes from the Sun's escape speed at its surface (618 km/s), the collision from the
IAU 2015 nominal solar radius.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ephemeris.constants import AU_M, GM_SUN_M3S2
from ephemeris.timescales import MissionTime
from sim.cli import main
from sim.formats import FormatError
from sim.formats.oem import write_oem_states
from sim.truth.oem_trajectory import load_oem_trajectory

SCENARIOS = Path(__file__).parents[1] / "scenarios"
T0_S = 8.5e8                  # 2026-12 TDB, inside DE421 and the onboard window


def _circular_oem(path, v_scale=1.0, v_override_mps=None, degree=None) -> Path:
    radius = 1.5 * AU_M
    w = np.sqrt(GM_SUN_M3S2 / radius**3)
    t = np.arange(48) * 3600.0
    r = radius * np.stack([np.cos(w * t), np.sin(w * t), 0 * t], axis=-1)
    v = radius * w * np.stack([-np.sin(w * t), np.cos(w * t), 0 * t], axis=-1) * v_scale
    if v_override_mps is not None:
        v[:] = v_override_mps
    write_oem_states(path, MissionTime.from_seconds(T0_S + t), np.hstack([r, v]))
    if degree is not None:
        text = path.read_text().replace("INTERPOLATION_DEGREE = 5",
                                        f"INTERPOLATION_DEGREE = {degree}")
        path.write_text(text)
    return path


def test_the_circular_orbit_itself_is_flown(tmp_path):
    traj = load_oem_trajectory(_circular_oem(tmp_path / "ok.oem"))
    r, _ = traj.state(np.array([T0_S + 10.5 * 3600.0]))
    assert abs(np.linalg.norm(r) / (1.5 * AU_M) - 1.0) < 1e-9


def test_states_at_400000_kms_are_refused(tmp_path):
    path = _circular_oem(tmp_path / "fast.oem", v_override_mps=[4.0e8, 0.0, 0.0])
    with pytest.raises(FormatError, match=r"fast.oem: state 0: speed 400000 km/s, above 1000"):
        load_oem_trajectory(path)


# m/s written where km/s belong (x 1e-3), or a velocity off by 10 (243 km/s: under the speed
# bound, so only the positions' differences can see it); x 1e3 is the speed bound's (24,000 km/s)
@pytest.mark.parametrize("v_scale", [1e-3, 10.0])
def test_velocities_in_the_wrong_unit_are_refused_against_the_positions(tmp_path, v_scale):
    path = _circular_oem(tmp_path / "units.oem", v_scale=v_scale)
    with pytest.raises(FormatError, match=r"units.oem: states .*: the velocities differ from "
                                          r"the positions' difference"):
        load_oem_trajectory(path)


@pytest.mark.parametrize("degree", ["0", "-1", "16", "99"])
def test_interpolation_degree_out_of_range_is_refused(tmp_path, degree):
    path = _circular_oem(tmp_path / "deg.oem", degree=degree)
    with pytest.raises(FormatError, match=rf"INTERPOLATION_DEGREE = {degree} not supported"):
        load_oem_trajectory(path)


def test_static_start_at_the_ssb_falls_into_the_sun_and_is_refused_early(tmp_path, capsys):
    # at the SSB in 2027 the Sun's centre is about 1.1 solar radii away: the craft falls in
    text = (SCENARIOS / "static_1au_x.toml").read_text()
    text = text.replace("position_au = [1.0, 0.0, 0.0]", "position_au = [0.0, 0.0, 0.0]")
    text = text.replace("days = 60.0", "days = 1.2")
    path = tmp_path / "ssb.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "enters the sun" in err and "radius 695700 km" in err


# A manoeuvre inside one segment (an OEM from another tool with a burn between two states). The
# file is made here by integrating two arcs with scipy's solve_ivp (DOP853) under the Sun,
# Earth and Jupiter of DE421 around an impulsive dv at 12 h + 1234 s (inside the hourly step
# 12-13). Before: 10 m/s was flown without a word (the positions' test misses it by 1.6 m/s),
# 100 m/s was "velocity or position in the wrong unit, or not one trajectory".
def _burn_oem(path, dv_mps) -> Path:
    from scipy.integrate import solve_ivp

    from ephemeris.constants import GM_M3S2
    from ephemeris.planets import default_de421

    eph = default_de421()

    def rhs(t, y):
        a = np.zeros(3)
        for body in ("sun", "earth", "jupiter"):
            d = y[:3] - eph.posvel(body, np.array([T0_S + t]))[0][0]
            a -= GM_M3S2[body] * d / np.linalg.norm(d) ** 3
        return np.concatenate([y[3:], a])

    r_sun, v_sun = eph.posvel("sun", np.array([T0_S]))
    y0 = np.concatenate([r_sun[0] + [1.5 * AU_M, 0, 0],
                         v_sun[0] + [0, np.sqrt(GM_SUN_M3S2 / (1.5 * AU_M)), 0]])
    t = np.arange(48) * 3600.0
    t_burn = 12 * 3600.0 + 1234.0
    kw = dict(method="DOP853", rtol=1e-12, atol=1e-6, dense_output=True)
    before = solve_ivp(rhs, (0.0, t_burn), y0, **kw)
    y_b = before.y[:, -1].copy()
    y_b[3:] += dv_mps
    after = solve_ivp(rhs, (t_burn, t[-1]), y_b, **kw)
    xv = np.array([before.sol(x) if x <= t_burn else after.sol(x) for x in t])
    write_oem_states(path, MissionTime.from_seconds(T0_S + t), xv)
    return path


def test_the_two_arcs_without_a_burn_are_one_trajectory(tmp_path):
    traj = load_oem_trajectory(_burn_oem(tmp_path / "none.oem", np.zeros(3)))
    assert traj.t_end_s - traj.t_start_s == 47 * 3600.0


@pytest.mark.parametrize("dv_size", [10.0, 100.0])
def test_a_burn_inside_the_segment_is_named_as_a_manoeuvre(tmp_path, dv_size):
    import re

    dv = np.array([0.6, -0.8, 0.0]) * dv_size
    path = _burn_oem(tmp_path / "burn.oem", dv)
    with pytest.raises(FormatError) as info:
        load_oem_trajectory(path)
    msg = str(info.value)
    assert "burn.oem: states 12-13: a manoeuvre inside the segment" in msg
    assert "the states before and after agree with gravity" in msg
    got = re.search(r"impulsive burn of ([0-9.e+-]+) m/s about ([0-9]+) s after state 12", msg)
    assert got, msg
    assert float(got.group(1)) == pytest.approx(dv_size, rel=1e-3)   # the dv integrated in
    assert abs(float(got.group(2)) - 1234.0) < 20.0                    # and when
    assert "wrong unit" not in msg
