"""Onboard fixed-step propagator against the truth propagator and against scipy DOP853.

    python benchmarks/propagation.py [--json] [--table]

Set-up: the default cruise (sim.truth.cruise_design, 2026 minimum-C3 transfer), starting at Earth's SOI
exit. Both propagators use the same force model (Sun, planets and Moon from the onboard ephemeris
product, SRP with Cr 1.2 and A/m 0.01 m^2/kg, 1PN solar term) and the same ephemeris source (the
onboard product); the truth propagator (sim.truth.dynamics, separate code, DOP853 at rtol 1e-13) is the
reference.

Figures:
- ``pos_diff_30d_m``, ``pos_diff_cruise_m``: |r_fixed - r_truth| after 30 days / the whole cruise.
- ``stm_rel_error_30d``: STM against central finite differences of the propagator itself, worst
  over the four 3x3 blocks of max|dPhi| / max|Phi_block|.
- ``cruise_with_stm_s``: wall time of the whole cruise with STM (best of 3).
- ``speedup_vs_dop853``: scipy DOP853 integrating the same onboard force model (flightnav.dynamics)
  at the loosest rtol in 1e-7..1e-13 whose 30-day error is no larger than the fixed-step's
  (the tightest if none is), timed against the fixed-step propagator in the same run, state only;
  ``speedup_vs_dop853_with_stm`` the same with the variational equations in both.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from ephemeris.onboard import OnboardEphemeris  # noqa: E402
from flightnav.dynamics import Dynamics  # noqa: E402
from flightnav.propagator import FixedStepPropagator  # noqa: E402
from sim.truth.cruise_design import default_cruise, load_design  # noqa: E402
from sim.truth.dynamics import TruthForceModel, propagate_truth  # noqa: E402


def _best_time(fn, repeats=3):
    best = np.inf
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _dop853(dyn, x0, t0, dt, rtol, with_stm):
    a = np.zeros(3)
    G = np.zeros((3, 3))
    Gv = np.zeros((3, 3))

    def rhs(tau, y):
        out = np.empty_like(y)
        if with_stm:
            dyn.evaluate(t0 + tau, y[0:3], y[3:6], dyn.cr, a, G, Gv)
            phi = y[6:42].reshape(6, 6)
            dphi = out[6:42].reshape(6, 6)
            dphi[0:3] = phi[3:6]
            dphi[3:6] = G @ phi[0:3] + Gv @ phi[3:6]
        else:
            dyn.evaluate(t0 + tau, y[0:3], y[3:6], dyn.cr, a)
        out[0:3] = y[3:6]
        out[3:6] = a
        return out

    y0 = np.concatenate([x0, np.eye(6).reshape(-1)]) if with_stm else x0
    atol = np.full(y0.size, 1e-12)
    atol[0:3] = 1e-6
    sol = solve_ivp(rhs, (0.0, dt), y0, method="DOP853", rtol=rtol, atol=atol)
    return sol.y[0:6, -1]


def _stm_fd_error(prop, x0, t0, dt):
    st, _, phi, _ = prop.propagate(x0, t0, dt, with_stm=True, n_steps=prop.n_steps_for(dt))
    phi = phi.copy()
    fd = np.zeros((6, 6))
    eps = np.array([100.0] * 3 + [1e-3] * 3)
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps[k]
        xp = prop.propagate(x0 + e, t0, dt, False, prop.n_steps_for(dt))[1].copy()
        xm = prop.propagate(x0 - e, t0, dt, False, prop.n_steps_for(dt))[1].copy()
        fd[:, k] = (xp - xm) / (2 * eps[k])
    worst = 0.0
    for i in (slice(0, 3), slice(3, 6)):
        for j in (slice(0, 3), slice(3, 6)):
            worst = max(worst, float(np.max(np.abs(fd[i, j] - phi[i, j])) / np.max(np.abs(phi[i, j]))))
    return worst, float(np.linalg.det(phi))


def method_table(dyn, x0, t0, ref30):
    rows = []
    for method, step_s, nodes in [("rk4", 3600.0, 0), ("rk4", 10800.0, 0), ("rk8", 43200.0, 0),
                                  ("rk8", DAY_S, 0), ("rk8", 2 * DAY_S, 0),
                                  ("picard", 3600.0, None), ("picard", DAY_S, None),
                                  ("picard", 5 * DAY_S, None), ("picard", 10 * DAY_S, None),
                                  ("picard", 10 * DAY_S, 16), ("picard", 20 * DAY_S, None),
                                  ("picard", 30 * DAY_S, 32), ("picard", 30 * DAY_S, None)]:
        p = FixedStepPropagator(dyn, step_s=step_s, method=method, nodes=nodes)
        n = p.n_steps_for(30 * DAY_S)
        el, res = _best_time(lambda: p.propagate(x0, t0, 30 * DAY_S, True, n), repeats=2)
        rows.append({"method": method, "step_days": step_s / DAY_S,
                     "nodes": p.degree_for(step_s) if method == "picard" else None,
                     "status": int(res[0]),
                     "err_30d_m": float(np.linalg.norm(res[1][0:3] - ref30)), "time_s": el})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--table", action="store_true", help="also measure the method/step table")
    args = ap.parse_args(argv)
    configure_astropy()
    design = load_design()
    if design is None:
        default_cruise()
        design = load_design()
    eph = OnboardEphemeris.load_default()
    dyn = Dynamics(eph, area_to_mass_m2kg=0.01, cr=1.2, srp=True, relativity=True)
    force = TruthForceModel(cr=1.2, area_to_mass_m2kg=0.01, srp=True, relativity=True,
                            bodies=tuple(eph.bodies))
    t0 = float(design["t_start_s"])
    t_cruise = float(design["t_end_s"]) - t0
    x0 = np.concatenate([design["r0_m"], design["v0_mps"]])
    ref = propagate_truth(x0[0:3], x0[3:6], t0, t0 + t_cruise, force, eph, rtol=1e-13,
                          atol_m=1e-6, atol_mps=1e-12)
    d30 = 30 * DAY_S
    ref30 = ref.state(t0 + d30)[0]
    ref_end = ref.state(t0 + t_cruise)[0]

    prop = FixedStepPropagator(dyn)          # the defaults under test
    n30 = prop.n_steps_for(d30)
    st30, x30, _, _ = prop.propagate(x0, t0, d30, with_stm=False, n_steps=n30)
    pos_diff_30d = float(np.linalg.norm(x30[0:3] - ref30))
    n_cr = prop.n_steps_for(t_cruise)
    cruise_s, res = _best_time(lambda: prop.propagate(x0, t0, t_cruise, True, n_cr))
    st_cr, x_cr, _, dtau = res
    pos_diff_cruise = float(np.linalg.norm(x_cr[0:3] - ref_end))
    dtau_diff = float(dtau - ref.tdb_minus_tau_s(t0 + t_cruise))
    stm_err, det = _stm_fd_error(prop, x0, t0, d30)

    fixed_state_s, _ = _best_time(lambda: prop.propagate(x0, t0, d30, False, n30), repeats=7)
    fixed_stm_s, _ = _best_time(lambda: prop.propagate(x0, t0, d30, True, n30), repeats=7)
    chosen = None
    tried = []
    for rtol in (1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13):
        x = _dop853(dyn, x0, t0, d30, rtol, False)
        err = float(np.linalg.norm(x[0:3] - ref30))
        tried.append({"rtol": rtol, "err_30d_m": err})
        if err <= pos_diff_30d:
            chosen = rtol
            break
    reached = chosen is not None
    chosen = chosen if reached else 1e-13
    dop_state_s, _ = _best_time(lambda: _dop853(dyn, x0, t0, d30, chosen, False), repeats=7)
    dop_stm_s, _ = _best_time(lambda: _dop853(dyn, x0, t0, d30, chosen, True), repeats=7)

    out = {
        "pos_diff_30d_m": pos_diff_30d,
        "pos_diff_cruise_m": pos_diff_cruise,
        "stm_rel_error_30d": stm_err,
        "cruise_with_stm_s": cruise_s,
        "speedup_vs_dop853": dop_state_s / fixed_state_s,
        "speedup_vs_dop853_with_stm": dop_stm_s / fixed_stm_s,
        "dop853_rtol_matched": chosen,
        "dop853_reached_fixed_step_accuracy": reached,
        "dop853_30d_s": dop_state_s,
        "fixed_step_30d_s": fixed_state_s,
        "dop853_30d_with_stm_s": dop_stm_s,
        "fixed_step_30d_with_stm_s": fixed_stm_s,
        "tdb_minus_tau_diff_cruise_s": dtau_diff,
        "stm_det_minus_one_30d": det - 1.0,
        "cruise_days": t_cruise / DAY_S,
        "method": prop.method, "step_days": prop.step_s / DAY_S,
        "nodes": getattr(prop, "nodes", None),
        "status": [int(st30), int(st_cr)],
    }
    if args.table:
        out["table"] = method_table(dyn, x0, t0, ref30)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"fixed-step propagator: {out['method']}, step {out['step_days']} d, nodes {out['nodes']}")
    print(f"  30-day position difference vs truth propagator   {pos_diff_30d:.4f} m (<= 10)")
    print(f"  cruise ({out['cruise_days']:.1f} d) position difference    {pos_diff_cruise:.4f} m (<= 1000)")
    print(f"  cruise TDB - tau difference                      {dtau_diff:.2e} s")
    print(f"  STM vs central differences (30 d)                {stm_err:.2e} (<= 1e-6)")
    print(f"  STM determinant - 1 (30 d)                       {det - 1.0:.2e}")
    print(f"  cruise with STM, wall time                       {cruise_s:.4f} s (<= 2)")
    print(f"  DOP853 at rtol {chosen:g} (accuracy reached: {reached}) {dop_state_s:.4f} s vs "
          f"{fixed_state_s:.4f} s: speedup {out['speedup_vs_dop853']:.1f} (>= 10)")
    print(f"  with STM: {dop_stm_s:.4f} s vs {fixed_stm_s:.4f} s: speedup "
          f"{out['speedup_vs_dop853_with_stm']:.1f}")
    if args.table:
        print("\n  method  step(d)  nodes  30-day error (m)  time with STM (s)")
        for r in out["table"]:
            print(f"  {r['method']:6s}  {r['step_days']:7.3f}  {str(r['nodes']):5s}  "
                  f"{r['err_30d_m']:16.4g}  {r['time_s']:.4f}   status {r['status']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
