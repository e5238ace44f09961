"""`[trajectory] kind = "oem"`: the truth flies the states of a CCSDS OEM file.

Reference: the default cruise's truth trajectory (`sim.truth.dynamics` propagator, DE421 forces, its own
proper-time integral) is sampled hourly and written as an OEM; the `oem` scenario must give back
its states to the interpolation error (Lagrange degree 5 on hourly states) and its TDB - tau to
the quadrature error, and fly a run whose results match the cruise run's.
"""

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime
from sim.loop import closed_loop
from sim.scenario import schema as scenario
from sim.formats.oem import write_oem_states
from sim.scenario.specs import truth_spec
from sim.truth.spec import TruthInputError
from sim.truth.world import build_world

NODE_STEP_S = 3600.0


def _cruise_scenario(days=2.0):
    base = scenario.load("short_consistency")
    return base.replace(scenario={"days": days, "seed": 3},
                        trajectory={"kind": "cruise_to_mars", "cruise_offset_days": 0.0})


def _write_cruise_oem(world, path, span_days):
    t0 = world.t0_s
    t = t0 + np.arange(0.0, span_days * DAY_S + NODE_STEP_S, NODE_STEP_S)
    r, v = world.trajectory.state(t)
    write_oem_states(path, MissionTime.from_seconds(t), np.hstack([r, v]), object_name="CRUISE")
    return t


@pytest.fixture(scope="module")
def cruise_and_oem(tmp_path_factory):
    path = tmp_path_factory.mktemp("oem") / "cruise.oem"
    scn = _cruise_scenario()
    world = build_world(truth_spec(_cruise_scenario(days=3.5)))      # the truth over 3.5 days and a margin
    _write_cruise_oem(world, path, 3.5)
    scn_oem = scn.replace(trajectory={"kind": "oem", "oem_file": str(path)})
    return scn, world, scn_oem, path


def test_oem_truth_matches_the_cruise_to_interpolation_error(cruise_and_oem):
    scn, world, scn_oem, _ = cruise_and_oem
    w_oem = build_world(truth_spec(scn_oem))
    assert abs(w_oem.t0_s - world.t0_s) < 1e-6              # OEM epochs carry microseconds
    t = world.t0_s + np.linspace(0.3, 3.2 * DAY_S / NODE_STEP_S, 400) * NODE_STEP_S
    r_ref, v_ref = world.trajectory.state(t)
    r, v = w_oem.trajectory.state(t)
    dr = np.max(np.linalg.norm(r - r_ref, axis=-1))
    dv = np.max(np.linalg.norm(v - v_ref, axis=-1))
    print(f"max |dr| {dr:.3e} m, max |dv| {dv:.3e} m/s")
    assert dr < 0.01 and dv < 1e-7        # measured 1.5 mm, 1.1e-8 m/s
    dtau = np.max(np.abs(w_oem.trajectory.tdb_minus_tau_s(t) - world.trajectory.tdb_minus_tau_s(t)))
    print(f"max |d(TDB - tau)| {dtau:.3e} s")
    assert dtau < 2e-10                   # measured 0.07 ns over 3 days


def test_oem_run_flies_like_the_cruise(cruise_and_oem):
    scn, _, scn_oem, _ = cruise_and_oem
    a = closed_loop.simulate(scn).summary
    b = closed_loop.simulate(scn_oem).summary
    print({k: (a[k], b[k]) for k in ("pos_err_rms_km", "measurements_accepted", "nees_mean")})
    assert b["measurements_accepted"] == a["measurements_accepted"] > 0
    assert abs(b["pos_err_rms_km"] - a["pos_err_rms_km"]) < 1e-3 * a["pos_err_rms_km"]


def test_oem_bad_input_refused_by_name(cruise_and_oem, tmp_path):
    _, _, scn_oem, path = cruise_and_oem
    with pytest.raises(TruthInputError, match="trajectory.oem_file: no such file"):
        build_world(truth_spec(scn_oem.replace(trajectory={"oem_file": str(tmp_path / "none.oem")})))
    with pytest.raises(TruthInputError, match="trajectory.oem_file: required"):
        build_world(truth_spec(scn_oem.replace(trajectory={"oem_file": ""})))
    with pytest.raises(TruthInputError, match="covers .* the run needs"):
        build_world(truth_spec(scn_oem.replace(scenario={"days": 4.0})))
    text = path.read_text()
    for old, new, key in (("SOLAR SYSTEM BARYCENTER", "EARTH", "CENTER_NAME = EARTH"),
                          ("REF_FRAME = ICRF", "REF_FRAME = ITRF2000", "REF_FRAME = ITRF2000"),
                          ("TIME_SYSTEM = TDB", "TIME_SYSTEM = UTC", "TIME_SYSTEM = UTC")):
        bad = tmp_path / f"bad_{key.split()[0]}.oem"
        bad.write_text(text.replace(old, new))
        with pytest.raises(TruthInputError, match=f"trajectory.oem_file: .*{key} not supported"):
            build_world(truth_spec(scn_oem.replace(trajectory={"oem_file": str(bad)})))
    with pytest.raises(TruthInputError, match="truth.manoeuvres"):
        build_world(truth_spec(scn_oem.replace(truth={"manoeuvres": [{"day": 1.0, "dv_mps": [0, 0, 1]}]})))


def test_oem_file_relative_to_the_scenario_file(cruise_and_oem, tmp_path):
    _, world, _, path = cruise_and_oem
    (tmp_path / "traj").mkdir()
    (tmp_path / "traj" / "c.oem").write_text(path.read_text())
    text = scenario.packaged_path("short_consistency").read_text()
    start = text.index("[trajectory]")
    end = text.index("[truth]")
    toml = (text[:start] + '[trajectory]\nkind = "oem"\noem_file = "traj/c.oem"\n\n'
            + text[end:]).replace("days = 10.0", "days = 2.0")
    (tmp_path / "mine.toml").write_text(toml)
    w = build_world(truth_spec(scenario.load(tmp_path / "mine.toml")))
    assert abs(w.t0_s - world.t0_s) < 1e-6
