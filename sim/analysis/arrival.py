"""Arrival products of a run with manoeuvres: Mars B-plane knowledge and delivery errors.

Aim point: the design's B-plane (`design_aim`: the design cruise propagated with the design's
forces, DE421 Mars, ecliptic reference) at the B-plane epoch ``t_b`` (the design's Mars SOI entry)
unless the scenario gives one. Quantities (B.T, B.R in km):

* at each burn (telemetry: the navigator's burn log): the filter's predicted B-plane (post-burn
  estimate propagated to t_b by the onboard targeting propagator, covariance through its STM and
  the conic's partials) and its 3-sigma ellipse; the truth's B-plane as of that epoch (post-burn
  true state, same propagator with the TRUE SRP scale, no unmodelled acceleration: stated
  approximation); knowledge error = filter - truth, predicted delivery = truth - aim;
* at arrival: the truth's actual B-plane (the truth trajectory itself at t_b, every burn
  executed), delivery error = truth - aim;
* the truth's B-planes are taken about the truth's Mars: DE421's plus the seed's ephemeris offset
  in the realistic world, about which the true craft moves; the filter's about DE421's, the Mars
  it carries. So the knowledge and delivery errors include the error of the flight's and the
  ground's Mars, as they would in flight. `delivery_error_vs_de421_mars_km` gives the delivery
  error about DE421's Mars for comparison (equal in the idealised world); the filter's final estimate propagated to t_b
  (knowledge error); the predicted delivery covariance = the B-plane covariance of the filter
  right after the last burn (it includes the burn's execution covariance); the normalised
  delivery error d' C^-1 d (chi-square, 2 dof, if the filter is consistent).
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.dynamics import Dynamics
from flightnav.guidance import TargetingStatus
from flightnav.propagator import FixedStepPropagator
from sim.ground.guidance_load import bplane_km


# ---- B-plane mapping of a filter state ---------------------------------------------------------

def _propagator(nav, srp_scale=None):
    """The navigator's targeting propagator (or one like it); srp_scale fixes the SRP scale."""
    d = nav.config.dynamics
    dyn = Dynamics(nav.ephemeris, area_to_mass_m2kg=d.area_to_mass_m2_kg,
                   cr=d.cr_apriori * (1.0 if srp_scale is None else srp_scale), srp=True,
                   relativity=d.relativity)
    return FixedStepPropagator(dyn, step_s=nav.config.guidance.step_s,
                               estimate_srp_scale=srp_scale is None)


def _to_bplane(prop, x_dyn, t_s, t_b):
    dt = t_b - t_s
    st, xb, phi, _ = prop.propagate(np.array(x_dyn, float), t_s, dt, with_stm=True,
                                    n_steps=prop.n_steps_for(dt))
    if st != 0:
        return None, None
    return xb.copy(), phi.copy()


def _partials(xb, t_b):
    """d(B.T, B.R) km / d(r, v) of the SSB state at t_b (central differences of the conic)."""
    steps = np.array([10.0] * 3 + [1e-3] * 3)
    J = np.zeros((2, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = steps[k]
        bp, _ = bplane_km(xb[:3] + d[:3], xb[3:6] + d[3:], t_b)
        bm, _ = bplane_km(xb[:3] - d[:3], xb[3:6] - d[3:], t_b)
        J[:, k] = (bp - bm) / (2 * steps[k])
    return J


def filter_bplane(nav, x, P, t_s, t_b):
    """Predicted (B.T, B.R) km and its 2x2 covariance (km^2) of a filter state/covariance."""
    prop = _propagator(nav)
    x_dyn = np.concatenate([x[0:6], [x[8] if nav.estimate_srp else 1.0]])
    idx = [0, 1, 2, 3, 4, 5, 8] if nav.estimate_srp else [0, 1, 2, 3, 4, 5]
    if not nav.estimate_srp:
        prop = _propagator(nav, srp_scale=nav.srp_scale_fixed)
        x_dyn = x_dyn[:6]
    xb, phi = _to_bplane(prop, x_dyn, t_s, t_b)
    if xb is None:
        return None, None
    Pd = np.asarray(P)[np.ix_(idx, idx)]
    Pb = phi @ Pd @ phi.T
    J = _partials(xb, t_b)
    b, _ = bplane_km(xb[:3], xb[3:6], t_b)
    return b, J @ Pb[:6, :6] @ J.T


def ellipse_3sigma_km(C):
    """(semi-major, semi-minor, angle of the major axis from B.T, deg) of the 3-sigma ellipse."""
    w, V = np.linalg.eigh(0.5 * (C + C.T))
    w = np.maximum(w, 0.0)
    return (3 * math.sqrt(w[1]), 3 * math.sqrt(w[0]),
            math.degrees(math.atan2(V[1, 1], V[0, 1])))


# ---- the products of one run -------------------------------------------------------------------

def _row(b, C):
    if b is None:
        return {"status": "propagation_failed"}
    a, bmin, ang = ellipse_3sigma_km(C)
    return {"b_t_km": float(b[0]), "b_r_km": float(b[1]), "sigma3_major_km": a,
            "sigma3_minor_km": bmin, "ellipse_angle_deg": ang,
            "cov_km2": [[float(C[0, 0]), float(C[0, 1])], [float(C[1, 0]), float(C[1, 1])]]}


def truth_mars_offset(world, t_b):
    """(position m, velocity m/s) of the truth's Mars minus DE421's at t_b; None: the same Mars."""
    real = world.mismatch
    if real is None or not real.has_ephemeris_offset:
        return None
    return real.ephemeris_offset_m("mars", t_b), real.ephemeris_offset_rate_mps("mars", t_b)


def _truth_predicted(nav, world, t_s, t_b):
    """The truth's B-plane as of t_s (post-burn true state, onboard model with the true SRP)."""
    r, v = world.trajectory.state(np.array([t_s]))
    prop = _propagator(nav, srp_scale=world.srp_scale_true)
    xb, _ = _to_bplane(prop, np.concatenate([r[0], v[0]]), t_s, t_b)
    if xb is None:
        return None
    return bplane_km(xb[:3], xb[3:6], t_b, truth_mars_offset(world, t_b))[0]


def _burn_rows(nav, world, t_b, aim):
    executed = {round(t, 3): np.asarray(dv_x) for t, _dv, dv_x in world.burns}
    rows, last_C = [], None
    for e in nav.burns.log:
        b_f, C = filter_bplane(nav, e.x_after, e.P_after, e.epoch_s, t_b)
        b_t = _truth_predicted(nav, world, e.epoch_s, t_b)
        dv_x = executed.get(round(e.epoch_s, 3))
        row = {"epoch_day": (e.epoch_s - world.t0_s) / DAY_S, "source": e.source,
               "status": TargetingStatus(e.status).name, "iterations": e.iterations,
               "dv_commanded_mps": float(np.linalg.norm(e.dv_mps)),
               "dv_executed_mps": None if dv_x is None else float(np.linalg.norm(dv_x)),
               "filter": _row(b_f, C)}
        if b_f is not None and b_t is not None:
            row["knowledge_error_km"] = (b_f - b_t).tolist()
            row["predicted_delivery_error_km"] = (b_t - aim).tolist()
            if e.status == 0:
                last_C = C
        rows.append(row)
    return rows, last_C


def arrival_products(world, nav, records) -> dict:
    """summary.json's `arrival` table (see the module docstring)."""
    g = nav.config.guidance
    t_b = g.t_bplane_s
    aim = np.array([g.aim_b_t_m, g.aim_b_r_m]) / 1e3
    rows, C_del = _burn_rows(nav, world, t_b, aim)
    r, v = world.trajectory.state(np.array([t_b]))
    mars_off = truth_mars_offset(world, t_b)
    b_true, _ = bplane_km(r[0], v[0], t_b, mars_off)
    b_true_de421, _ = bplane_km(r[0], v[0], t_b)
    t_end = float(records["t_sec"][-1]) + float(records["t_frac"][-1])
    b_fin, C_fin = filter_bplane(nav, records["x"][-1], records["P"][-1], t_end, t_b)
    d = b_true - aim
    out = {"aim_b_t_km": float(aim[0]), "aim_b_r_km": float(aim[1]),
           "bplane_epoch_day": (t_b - world.t0_s) / DAY_S, "burns": rows,
           "n_tcm_ok": nav.burns.n_tcm_ok, "n_tcm_failed": nav.burns.n_tcm_failed,
           "dv_total_commanded_mps": float(sum(r_["dv_commanded_mps"] for r_ in rows)),
           "truth_b_t_km": float(b_true[0]), "truth_b_r_km": float(b_true[1]),
           "delivery_error_km": d.tolist(), "delivery_error_norm_km": float(np.hypot(*d)),
           "truth_mars": ("DE421 plus this seed's offset" if mars_off is not None else "DE421"),
           "truth_mars_offset_km": (0.0 if mars_off is None
                                    else float(np.linalg.norm(mars_off[0])) / 1e3),
           "delivery_error_vs_de421_mars_km": (b_true_de421 - aim).tolist(),
           "final_filter": _row(b_fin, C_fin)}
    if b_fin is not None:
        out["final_knowledge_error_km"] = (b_fin - b_true).tolist()
    if C_del is not None:
        out["predicted_delivery"] = _row(aim, C_del)
        out["delivery_nd2"] = float(d @ np.linalg.solve(C_del, d))
    return out


def format_arrival(a: dict) -> str:
    """Lines for `xnav run`: each burn and the arrival figures."""
    lines = []
    for b in a["burns"]:
        f = b["filter"]
        lines.append(f"{b['source']} day {b['epoch_day']:.1f}: {b['status']}, dv "
                     f"{b['dv_commanded_mps'] * 1e3:.2f} mm/s; predicted B-plane 3-sigma "
                     f"{f.get('sigma3_major_km', float('nan')):.1f} x "
                     f"{f.get('sigma3_minor_km', float('nan')):.1f} km")
    p = a.get("predicted_delivery", {})
    lines.append(f"arrival (B-plane at day {a['bplane_epoch_day']:.2f}): delivery error "
                 f"{a['delivery_error_norm_km']:.2f} km (B.T {a['delivery_error_km'][0]:+.2f}, "
                 f"B.R {a['delivery_error_km'][1]:+.2f}); filter 3-sigma "
                 f"{p.get('sigma3_major_km', float('nan')):.2f} x "
                 f"{p.get('sigma3_minor_km', float('nan')):.2f} km; dv total "
                 f"{a['dv_total_commanded_mps'] * 1e3:.2f} mm/s; TCMs ok {a['n_tcm_ok']}, "
                 f"failed {a['n_tcm_failed']}")
    return "\n".join(lines)
