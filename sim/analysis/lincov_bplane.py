"""The covariance of a covariance analysis mapped to the Mars B-plane, epoch by epoch.

At each sampled epoch t_j of the cruise the navigation covariance (filter's and true) is mapped
to the B-plane epoch t_b as a navigator would map it if it targeted from that knowledge: through
the STM of the reference trajectory from t_j to t_b and the conic partials of (B.T, B.R) at t_b
(`sim.analysis.arrival.filter_bplane` does the same for one state). What it leaves out, as that
function does: the measurements after t_j, the execution errors of TCMs after t_j, and the
process noise and forcing (ephemeris offsets, constant acceleration) between t_j and t_b (late
in the cruise ~0.2 km 1-sigma against its ~14 km 3-sigma). It is the "mapped B-plane uncertainty
against data cut-off" of approach navigation.

The STMs are chained, Phi(t_b, t_j) = Phi(t_b, t_J) Phi(t_J, t_J-1) ... Phi(t_j+1, t_j), each
factor one propagation of the onboard targeting propagator (`arrival._propagator`: the filter's
force model, its SRP scale as a state) from the reference state at t_j, so that every epoch
costs one short propagation instead of one to t_b. `tests/test_lincov_bplane.py` checks the
chain against one direct propagation per epoch, and the mapping against central differences of
(B.T, B.R) of perturbed states propagated without an STM.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.status import PropagationStatus
from sim.analysis.arrival import _partials, _propagator, ellipse_3sigma_km
from sim.ground.guidance_load import bplane_km
from sim.truth.cruise_design import cached_or_new_design

SAMPLE_DAYS = 2.0        # default spacing of the mapped epochs (one short propagation each)


def bplane_epoch_s(res) -> float | None:
    """t_b of the analysis: the guidance's B-plane epoch, else the cruise design's (None if the
    trajectory is not the Mars cruise)."""
    cfg = res.inputs.config
    if cfg.guidance.t_bplane_s:
        return float(cfg.guidance.t_bplane_s)
    if res.inputs.scenario.trajectory.kind != "cruise_to_mars":
        return None
    return float(cached_or_new_design()["t_end_s"])     # `design_aim`'s t_b


def _dyn_state(x, est: bool) -> np.ndarray:
    return np.concatenate([x[0:6], [x[8]]]) if est else np.array(x[0:6], float)


def bplane_history(res, every_days: float = SAMPLE_DAYS) -> dict | None:
    """Per sampled epoch before t_b: the 2x2 B-plane covariance (km^2) of the true and of the
    filter's covariance, their 3-sigma ellipses; None without a B-plane epoch, or if the
    reference cannot be propagated to it."""
    t_b = bplane_epoch_s(res)
    if t_b is None:
        return None
    inp = res.inputs
    cfg = inp.config
    est = bool(cfg.filter.estimate_srp_scale)
    nav = SimpleNamespace(config=cfg, ephemeris=inp.ephemeris, estimate_srp=est)
    prop = _propagator(nav)
    idx = [0, 1, 2, 3, 4, 5, 8] if est else [0, 1, 2, 3, 4, 5]
    step = max(1, int(round(every_days * DAY_S / (res.t_s[1] - res.t_s[0]))))
    ks = np.arange(0, len(res.t_s), step)
    ks = ks[res.t_s[ks] < t_b]
    if ks.size == 0:
        return None
    # chain backwards from t_b: M = Phi(t_b, t_k) for each sampled k
    ends = np.append(res.t_s[ks[1:]], t_b)
    n = len(idx)
    M = np.zeros((ks.size, n, n))
    acc = np.eye(n)
    xb = None
    for j in range(ks.size - 1, -1, -1):
        k = ks[j]
        dt = float(ends[j] - res.t_s[k])
        st, x_end, phi, _ = prop.propagate(_dyn_state(res.x_ref[k], est), float(res.t_s[k]), dt,
                                           with_stm=True, n_steps=prop.n_steps_for(dt))
        if st != PropagationStatus.OK:
            return None
        if xb is None:
            xb = x_end.copy()              # the reference at t_b
        acc = acc @ phi
        M[j] = acc
    J = _partials(xb, t_b)                 # (2, 6)
    G = J @ M[:, :6, :]                    # (k, 2, n): d(B.T, B.R) km / d state at t_k
    b, _ = bplane_km(xb[:3], xb[3:6], t_b)
    out = {"t_bplane_s": t_b, "b_t_km": float(b[0]), "b_r_km": float(b[1]),
           "day": ((res.t_s[ks] - inp.t0_s) / DAY_S).tolist()}
    for key, P in (("true", res.P_true), ("filter", res.P_filter)):
        Pk = P[ks][:, idx][:, :, idx]
        C = G @ Pk @ G.transpose(0, 2, 1)
        ell = np.array([ellipse_3sigma_km(c) for c in C])
        out[key] = {"cov_km2": C, "sigma3_major_km": ell[:, 0], "sigma3_minor_km": ell[:, 1],
                    "angle_deg": ell[:, 2],
                    "sigma_b_t_km": np.sqrt(C[:, 0, 0]), "sigma_b_r_km": np.sqrt(C[:, 1, 1])}
    return out


def summary_rows(hist: dict, every_days: float = 10.0) -> dict:
    """The history for the JSON summary: t_b, the reference's (B.T, B.R), rows every ~10 days."""
    d = np.asarray(hist["day"])
    picks = sorted({int(np.argmin(np.abs(d - day))) for day in np.arange(0.0, d[-1] + 1e-9,
                                                                         every_days)}
                   | {len(d) - 1})
    rows = [{"day": float(d[i]),
             **{f"{key}_sigma3_km": [float(hist[key]["sigma3_major_km"][i]),
                                     float(hist[key]["sigma3_minor_km"][i])]
                for key in ("true", "filter")},
             "true_angle_deg": float(hist["true"]["angle_deg"][i])} for i in picks]
    return {"t_bplane_s": hist["t_bplane_s"], "reference_b_km": [hist["b_t_km"], hist["b_r_km"]],
            "rows": rows}


def write_csv(hist: dict, path) -> str:
    t, f = hist["true"], hist["filter"]
    cols = np.column_stack([hist["day"], t["sigma3_major_km"], t["sigma3_minor_km"],
                            t["angle_deg"], t["sigma_b_t_km"], t["sigma_b_r_km"],
                            f["sigma3_major_km"], f["sigma3_minor_km"]])
    np.savetxt(path, cols, delimiter=",", fmt="%.6g", comments="",
               header="day,true_sigma3_major_km,true_sigma3_minor_km,true_angle_deg,"
                      "true_sigma_b_t_km,true_sigma_b_r_km,filter_sigma3_major_km,"
                      "filter_sigma3_minor_km")
    return str(path)


def plot(hist: dict, path, title: str = "", tcm_days=()) -> str:
    """Mapped B-plane 3-sigma against the day of the knowledge (PNG, log scale)."""
    # lazy: matplotlib ~0.5 s, only when a figure is asked for
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    d = hist["day"]
    ax.semilogy(d, hist["true"]["sigma3_major_km"], "k", label="true, semi-major")
    ax.semilogy(d, hist["true"]["sigma3_minor_km"], "k:", label="true, semi-minor")
    ax.semilogy(d, hist["filter"]["sigma3_major_km"], "C0--", lw=0.9, label="filter's, semi-major")
    for day in tcm_days:
        ax.axvline(day, color="C3", lw=0.6, alpha=0.6)
    ax.set_xlabel("day of cruise (knowledge epoch; no measurements or burns after it)")
    ax.set_ylabel("B-plane 3-sigma at Mars (km)")
    ax.set_title(title or "mapped B-plane uncertainty")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
