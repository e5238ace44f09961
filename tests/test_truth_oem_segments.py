"""`xnav run --truth-oem FILE` of a run with an executed TCM: one OEM segment per coast arc.

References: the `oem` package (CCSDS 502.0-B-3 reader, independent of xnav's) reads the file's
segments; the run's own truth (`res.world.trajectory`, DOP853 arcs re-propagated at the burn, and
the burn's executed dv as the world recorded it) gives the states at the file's epochs; xnav's
dynamics check (`check_trajectory`) holds each segment to one coast; and the file flies as the
truth of another run across the burn.
"""

import pytest
import numpy as np
from oem import OrbitEphemerisMessage

from sim.loop import closed_loop
from sim.loop.truth_export import write_truth_oem
from sim.scenario import schema as scenario
from sim.truth.oem_trajectory import load_oem_trajectory
from tests.oem_runs import fly_oem


def _tcm_run(tmp_path):
    """The TCM scenario for 3 days, its one TCM at day 1.5 of the run (departure + 4.6 days; the
    run starts at Earth's SOI exit, 3.1 days after departure)."""
    scn_file = tmp_path / "tcm_short.toml"
    scn_file.write_text('[scenario]\nextends = "cruise_to_mars_tcm_idealised"\nname = "tcm_short"\n'
                        'days = 3\n[guidance]\ntcm_days = [4.6]\n')
    return closed_loop.run_scenario(scenario.load(str(scn_file)), out_dir=tmp_path / "run",
                                    plots=False)


@pytest.mark.slow     # 7-14 s: CI's `make test` runs it, the developer's fast tier does not
def test_a_truth_with_a_burn_is_one_segment_per_arc_and_reads_back_and_flies(tmp_path, capsys):
    res = _tcm_run(tmp_path)
    assert len(res.world.burns) == 1
    t_burn, _, dv_executed = res.world.burns[0]
    path = tmp_path / "truth.oem"
    write_truth_oem(path, res)

    segs = list(OrbitEphemerisMessage.open(str(path)).segments)
    assert len(segs) == 2
    epochs = []
    for k, seg in enumerate(segs):
        st = list(seg.states)
        t = np.array([(s.epoch.tdb.jd1 - 2451545.0) * 86400.0 + s.epoch.tdb.jd2 * 86400.0
                      for s in st])
        xv = np.array([np.concatenate([s.position, s.velocity]) for s in st]) * 1e3
        r, v = res.world.trajectory.state(t)
        if k == 0:            # the arc before the burn ends with the pre-burn state
            v[-1] = v[-1] - dv_executed
        dr = np.max(np.linalg.norm(xv[:, :3] - r, axis=1))
        dv = np.max(np.linalg.norm(xv[:, 3:] - v, axis=1))
        with capsys.disabled():                    # fly_oem below reads capsys
            print(f"segment {k + 1}: {len(t)} states, truth - file {dr:.3g} m, {dv:.3g} m/s")
        # the file's 15 digits (1.5e11 m: 1.5 mm) and its epochs to 1 us (30 km/s: 3 cm)
        assert dr < 0.05 and dv < 1e-6
        epochs.append(t)
    assert abs(epochs[0][-1] - t_burn) < 1e-6 and abs(epochs[1][0] - t_burn) < 1e-6

    traj = load_oem_trajectory(path)           # xnav's reader: each segment one coast
    assert traj.coast_warning is None
    t_all = np.concatenate(epochs)
    r_x, v_x = traj.state(t_all)
    r_t, v_t = res.world.trajectory.state(t_all)
    assert np.max(np.linalg.norm(r_x - r_t, axis=1)) < 0.05
    assert np.max(np.linalg.norm(v_x - v_t, axis=1)) < 1e-6     # post-burn at the burn epoch
    mid = 0.5 * (t_all[1:] + t_all[:-1])                          # between the states
    mid = mid[np.abs(mid - t_burn) > 1.0]
    miss = np.max(np.linalg.norm(traj.state(mid)[0] - res.world.trajectory.state(mid)[0], axis=1))
    with capsys.disabled():
        print(f"between states: xnav's interpolation - truth {miss:.3g} m")
    assert miss < 1.0
    tau_x = traj.tdb_minus_tau_s(mid) - traj.tdb_minus_tau_s(np.array([t_all[0]]))
    tau_t = (res.world.trajectory.tdb_minus_tau_s(mid)
             - res.world.trajectory.tdb_minus_tau_s(np.array([t_all[0]])))
    assert np.max(np.abs(tau_x - tau_t)) < 1e-9

    out = fly_oem(capsys, tmp_path, path, 2.0)     # across the burn at day 1.5
    assert out["measurements_accepted"] > 0
