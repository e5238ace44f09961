"""TCM targeting on the 2026 Earth-Mars cruise: iterations, delta-v, time and TRUE delivery miss.

At each of the typical TCM epochs (L+15 d, L+60 d, E-45 d, E-8 d; L the Lambert departure, E the
design's closest approach) the craft's truth state gets a velocity error of ``--error-mps`` (fixed
direction); ``flightnav.guidance.BPlaneTargeter`` (onboard ephemeris, Picard propagator with the
truth's Cr, perfect knowledge) computes the correction aiming at the unperturbed design's B-plane
at Mars SOI entry; the truth (sim.truth.dynamics, DOP853) then flies error + correction and its B-plane
miss (m) and closest-approach time change (s) are reported. ``--cr`` sets the onboard Cr (1.2,
the flight a-priori, shows the delivery error of an SRP-model error of 0.1 in Cr).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from ephemeris.onboard import OnboardEphemeris  # noqa: E402
from flightnav.bplane import planet_relative_bplane  # noqa: E402
from flightnav.dynamics import Dynamics  # noqa: E402
from flightnav.guidance import BPlaneTargeter, TargetingConfig  # noqa: E402
from flightnav.propagator import FixedStepPropagator  # noqa: E402
from sim.truth.cruise_design import load_design  # noqa: E402
from sim.truth.dynamics import (Manoeuvre, TruthForceModel, default_positions,  # noqa: E402
                                propagate_truth)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--error-mps", type=float, default=1.0)
    ap.add_argument("--cr", type=float, default=1.3)
    args = ap.parse_args(argv)
    configure_astropy()
    d = load_design()
    r0, v0, t0, t_b = np.array(d["r0_m"]), np.array(d["v0_mps"]), d["t_start_s"], d["t_end_s"]
    de = default_positions()
    im = de.bodies.index("mars")
    rb, vb = np.zeros((len(de.bodies), 3)), np.zeros((len(de.bodies), 3))
    de.posvel_into(t_b, rb, vb)

    def truth_bplane(force):
        r, v = propagate_truth(r0, v0, t0, t_b, force).state(t_b)
        return planet_relative_bplane(r, v, rb[im], vb[im], float(de.gm_m3s2[im]))

    aim = truth_bplane(TruthForceModel())
    prop = FixedStepPropagator(Dynamics(OnboardEphemeris.load_default(), area_to_mass_m2kg=0.01,
                                        cr=args.cr))
    err = np.array([0.6, -0.5, 0.6]) / np.linalg.norm([0.6, -0.5, 0.6]) * args.error_mps
    tr0 = propagate_truth(r0, v0, t0, t_b, TruthForceModel())
    epochs = {"L+15d": d["departure_s"] + 15 * DAY_S, "L+60d": d["departure_s"] + 60 * DAY_S,
              "E-45d": d["closest_approach_s"] - 45 * DAY_S,
              "E-8d": d["closest_approach_s"] - 8 * DAY_S}
    rows = []
    for name, t_tcm in epochs.items():
        for target_time in (False, True):
            r, v = tr0.state(t_tcm)
            tg = BPlaneTargeter(prop, TargetingConfig(target_time=target_time))
            t = time.perf_counter()
            res = tg.solve(np.concatenate([r, v + err]), t_tcm, t_b, aim.b_dot_t_m, aim.b_dot_r_m,
                           t_b + aim.time_to_periapsis_s)
            wall = time.perf_counter() - t
            got = truth_bplane(TruthForceModel(manoeuvres=(Manoeuvre(t_tcm,
                                                                     tuple(err + res.dv_mps)),)))
            rows.append({"tcm": name, "target_time": target_time, "status": res.status.name,
                         "iterations": res.iterations,
                         "dv_mps": round(float(np.linalg.norm(res.dv_mps)), 5),
                         "truth_bplane_miss_m": round(float(np.hypot(
                             got.b_dot_t_m - aim.b_dot_t_m, got.b_dot_r_m - aim.b_dot_r_m)), 2),
                         "truth_tca_change_s": round(float(got.time_to_periapsis_s
                                                           - aim.time_to_periapsis_s), 2),
                         "solve_s": round(wall, 3)})
    out = {"error_mps": args.error_mps, "onboard_cr": args.cr, "truth_cr": 1.3, "rows": rows}
    if args.json:
        print(json.dumps(out))
    else:
        for row in rows:
            print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
