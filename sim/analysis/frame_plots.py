"""A run's errors in the frames a navigator reads them in, against calendar dates.

RTN: radial / transverse (along-track) / normal of the TRUE heliocentric state (DE421 Sun), so
that a radial error is the one the pulsar geometry leaves weakest or not. B-plane: the S, T, R
axes (T in the ecliptic, `flightnav.bplane`) of the true Mars-relative state at the run's last
record: on approach the arrival asymptote's; early in the cruise the direction the craft comes
from toward Mars (the Sun still bends it). Errors truth - estimate with the filter's 3 sigma
rotated into the same axes (sqrt of the diagonal of M P M').
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ephemeris.constants import GM_M3S2
from ephemeris.planets import default_de421
from flightnav.bplane import BPlaneStatus, planet_relative_bplane
from sim.analysis.date_axis import as_datetime64
from sim.analysis.plots import error_figure
from sim.analysis.rtn import rtn_basis


def rotate(M, err, P) -> tuple[np.ndarray, np.ndarray]:
    """Errors (K, 3) and 1-sigma (K, 3) in the frame whose rows are M (K, 3, 3) or (3, 3)."""
    M = np.broadcast_to(M, (len(err), 3, 3))
    e = np.einsum("kij,kj->ki", M, err)
    Pr = np.einsum("kai,kij,kbj->kab", M, P, M, optimize=True)
    return e, np.sqrt(np.maximum(np.diagonal(Pr, axis1=1, axis2=2), 0.0))


def rtn_of_truth(t_s, truth) -> np.ndarray:
    """RTN basis (K, 3, 3) of the true heliocentric states (truth (K, >= 6), SSB)."""
    r_sun, v_sun = default_de421().posvel("sun", np.asarray(t_s, np.float64))
    return rtn_basis(truth[:, 0:3] - r_sun, truth[:, 3:6] - v_sun)


def bplane_axes(t_s: float, truth_state) -> np.ndarray | None:
    """(3, 3) rows S, T, R of the true Mars-relative state at `t_s`, or None (no B-plane)."""
    mr, mv = default_de421().posvel("mars", float(t_s))
    bp = planet_relative_bplane(truth_state[0:3], truth_state[3:6], mr, mv, GM_M3S2["mars"],
                                "ecliptic", float(t_s))
    if bp.status != BPlaneStatus.OK:
        return None
    return np.array([bp.s_hat, bp.t_hat, bp.r_hat])


def frame_figures(out_dir, t_s, t_days, dates, truth, err, P, title: str) -> list[Path]:
    """position_error_rtn.png (km), velocity_error_rtn.png (mm/s), position_error_bplane.png
    (km; when the last true state has a Mars B-plane) in `out_dir`."""
    out = Path(out_dir)
    dates = None if dates is None else as_datetime64(dates)
    M = rtn_of_truth(t_s, truth)
    e_r, s_r = rotate(M, err[:, 0:3], P[:, 0:3, 0:3])
    e_v, s_v = rotate(M, err[:, 3:6], P[:, 3:6, 3:6])
    paths = [
        error_figure(out / "position_error_rtn.png", t_days, e_r / 1e3, s_r / 1e3,
                     ["radial", "along-track", "cross-track"], "km",
                     f"{title} position error (RTN of the true heliocentric state)", dates),
        error_figure(out / "velocity_error_rtn.png", t_days, e_v * 1e3, s_v * 1e3,
                     ["radial", "along-track", "cross-track"], "mm/s",
                     f"{title} velocity error (RTN)", dates),
    ]
    B = bplane_axes(t_s[-1], truth[-1])
    if B is not None:
        e_b, s_b = rotate(B, err[:, 0:3], P[:, 0:3, 0:3])
        paths.append(error_figure(out / "position_error_bplane.png", t_days, e_b / 1e3,
                                  s_b / 1e3, ["S (asymptote)", "T (ecliptic)", "R"], "km",
                                  f"{title} position error (Mars B-plane axes at the last record)",
                                  dates))
    return paths
