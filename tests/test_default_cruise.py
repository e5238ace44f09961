"""The main job's acceptance figures on the embedded default (issue: navigation filter and
closed loop): the whole 280-day cruise to Mars, seed 1, as `make run` runs it."""

import pytest

from sim.loop import closed_loop



from sim.scenario import schema as scenario
@pytest.mark.slow
def test_default_cruise_meets_its_figures():
    scn = scenario.load_default()
    assert scn.name == "cruise_to_mars" and scn.days == 280.0
    s = closed_loop.simulate(scn).summary
    print({k: s[k] for k in ("pos_err_rms_km", "vel_err_rms_mps", "nis_mean", "nees_mean")})
    assert s["pos_err_rms_km"] <= 10.0
    assert s["vel_err_rms_mps"] <= 0.01
    lo, hi = s["nis_interval_95"]
    assert lo <= s["nis_mean"] <= hi
    assert 0.5 * s["nees_dof"] <= s["nees_mean"] <= 2.0 * s["nees_dof"]
    # all three pulsars contribute; refusals are the faint B1821-24 dwells, not faults, and
    # (the realistic world) dwells refused between a glitch notice and the ground's fresh fit
    assert s["measurements_accepted"] >= 350
    assert set(s["measurements_rejected"]) <= {"toa_failed", "gate", "template_mismatch",
                                               "model_suspect"}
    assert s["measurements_rejected"].get("model_suspect", 0) <= 20
    # the template test's false alarms at its stated 1e-3: about 0.4 of ~420 dwells expected
    assert s["measurements_rejected"].get("template_mismatch", 0) <= 3
