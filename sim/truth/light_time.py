"""The truth's light-time geometry: exact spherical-wavefront delay craft -> SSB, solar Shapiro.

Written separately from the flight code's series (`flightnav/barycentre.py`) on purpose.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import AU_M, C_MPS, T_SUN_S


def true_ssb_delay_s(r_m, r_sun_m, n_hat, distance_m):
    """Exact spherical-wavefront geometric delay (D - |D n - r|)/c plus solar Shapiro (s).

    Written separately from the flight code's series on purpose: it is the simulator's truth.
    n_hat is one direction (3,) or one per epoch (..., 3) (proper motion during a dwell).
    """
    r = np.asarray(r_m, dtype=np.float64)
    n = np.asarray(n_hat, dtype=np.float64)
    if distance_m and np.isfinite(distance_m):
        dn = distance_m * n
        diff = dn - r
        # D - |Dn - r| = (2 n.r D - |r|^2) / (D + |Dn - r|): no cancellation
        geo = (2.0 * np.sum(r * n, axis=-1) * distance_m - np.sum(r * r, axis=-1)) / (
            distance_m + np.sqrt(np.sum(diff * diff, axis=-1)))
    else:
        geo = np.sum(r * n, axis=-1)
    s = r - np.asarray(r_sun_m, dtype=np.float64)
    sn = np.sqrt(np.sum(s * s, axis=-1))
    cos_term = sn + np.sum(s * n, axis=-1)
    return geo / C_MPS + 2.0 * T_SUN_S * np.log(cos_term / AU_M)


def true_direction_at(pulsar, ts):
    """The pulsar's direction at each node epoch: proper motion from POSEPOCH when the pulsar
    has it (`direction_icrf`; 1.4 us of delay per day for J0437-4715 at 1.5 AU, so per node, not
    per dwell), else its fixed `unit_vector_icrf`."""
    if hasattr(pulsar, "direction_icrf"):
        return pulsar.direction_icrf(ts)
    return np.asarray(pulsar.unit_vector_icrf, dtype=np.float64)
