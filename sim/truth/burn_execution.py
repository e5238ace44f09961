"""Truth side of a manoeuvre: the executed delta-v drawn from the commanded one.

The same three 1-sigma parameters as the flight model
(:func:`flightnav.guidance.execution_covariance`), but drawn as what they are physically, not
from that covariance:

* magnitude: the burn's size is scaled by ``1 + sigma_mag_frac * N(0, 1)``;
* pointing: the burn direction is rotated (exact Rodrigues rotation, scipy) by a rotation vector
  ``a e1 + b e2`` with ``a, b ~ N(0, sigma_point_rad)`` about two axes normal to the burn;
* fixed: an isotropic ``N(0, sigma_fixed_mps^2 I)`` vector is added.

Because the rotation is exact, the executed burn is shortened by ``1 - cos(angle)`` (a mean bias of
about ``-sigma_point^2 |dv|`` along the burn), a second-order effect the flight covariance leaves
out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ExecutionErrorModel:
    """1-sigma execution errors (scenario keys): magnitude fraction, pointing (rad per axis),
    fixed (m/s per axis)."""
    sigma_mag_frac: float = 0.0
    sigma_point_rad: float = 0.0
    sigma_fixed_mps: float = 0.0

    def __post_init__(self):
        for name in ("sigma_mag_frac", "sigma_point_rad", "sigma_fixed_mps"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"manoeuvre execution error: {name} must be finite and >= 0, "
                                 f"got {value}")


def _normal_axes(u):
    """Two unit vectors completing u to an orthonormal basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def draw_executed_dv(dv_commanded_mps, model: ExecutionErrorModel, rng: np.random.Generator,
                     n: int | None = None) -> np.ndarray:
    """Executed delta-v (ICRF, m/s): (3,) when ``n`` is None, else (n, 3) independent draws."""
    dv = np.asarray(dv_commanded_mps, dtype=float)
    if dv.shape != (3,) or not np.all(np.isfinite(dv)):
        raise ValueError(f"draw_executed_dv: commanded dv must be 3 finite numbers, got {dv}")
    m = 1 if n is None else int(n)
    mag = float(np.linalg.norm(dv))
    out = np.zeros((m, 3))
    if mag > 0.0:
        u = dv / mag
        e1, e2 = _normal_axes(u)
        angles = rng.normal(0.0, model.sigma_point_rad, size=(m, 2))
        rotvec = angles[:, :1] * e1 + angles[:, 1:] * e2
        # lazy: scipy.spatial ~0.1 s of imports, for runs that execute a burn only
        from scipy.spatial.transform import Rotation

        direction = Rotation.from_rotvec(rotvec).apply(u)
        scale = mag * (1.0 + model.sigma_mag_frac * rng.standard_normal(m))
        out += scale[:, None] * direction
    out += model.sigma_fixed_mps * rng.standard_normal((m, 3))
    return out[0] if n is None else out
