"""Dilution of precision (PDOP, GDOP, TDOP) for a set of pulsar directions.

Snapshot absolute navigation measures one range per pulsar, rho_i = n_i . r - c b (docs/physics.md
section 9; the paper's Equation 1), so the geometry matrix has rows ``[n_i', 1]`` when the clock
offset b is estimated (four or more pulsars) and rows ``n_i'`` when a good clock is assumed
(three or more pulsars). With equal, independent range errors sigma the position error is
PDOP * sigma, where PDOP = sqrt(trace((H'H)^-1)) over the position block; GDOP takes the whole
trace (position and c*b) and TDOP the clock element alone.

Flight code: pure numpy/scipy, no exceptions on bad geometry (status values and NaN instead).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from flightnav.status import DopStatus

#: Largest set handled (the matrices are tiny; the bound keeps the work bounded).
MAX_PULSARS = 64

# Condition-number limit of H'H beyond which the geometry counts as singular.
_MAX_CONDITION = 1e12


class Dop(NamedTuple):
    """Result of :func:`dilution_of_precision`.

    Attributes
    ----------
    status : int
        ``DopStatus.OK`` or one of its failure members (then the values are NaN).
    pdop : float
        Position dilution of precision.
    gdop : float
        Geometric dilution of precision (position and clock); equals ``pdop`` without a clock.
    tdop : float
        Clock (c*b) dilution of precision; NaN when the clock is not estimated.
    """

    status: int
    pdop: float
    gdop: float
    tdop: float


_NAN = float("nan")


def geometry_matrix(unit_vectors: np.ndarray, estimate_clock: bool) -> np.ndarray:
    """Rows ``[n_i', 1]`` (clock estimated) or ``n_i'`` (good clock) for unit vectors (m, 3)."""
    n = np.asarray(unit_vectors, dtype=float)
    if not estimate_clock:
        return n.copy()
    return np.hstack([n, np.ones((n.shape[0], 1))])


def dilution_of_precision(unit_vectors: np.ndarray, estimate_clock: bool) -> Dop:
    """PDOP, GDOP and TDOP of a pulsar set.

    Parameters
    ----------
    unit_vectors : ndarray, shape (m, 3)
        Directions to the pulsars (any one Cartesian frame; DOP does not depend on it).
    estimate_clock : bool
        True for rows ``[n', 1]`` (position and clock offset), False for a good clock.

    Returns
    -------
    Dop
        Status and the three dilutions (NaN unless ``status == DopStatus.OK``).
    """
    n = np.asarray(unit_vectors, dtype=float)
    if n.ndim != 2 or n.shape[1] != 3 or n.shape[0] > MAX_PULSARS or not np.all(np.isfinite(n)):
        return Dop(DopStatus.BAD_INPUT, _NAN, _NAN, _NAN)
    k = 4 if estimate_clock else 3
    if n.shape[0] < k:
        return Dop(DopStatus.TOO_FEW_PULSARS, _NAN, _NAN, _NAN)
    h = geometry_matrix(n, estimate_clock)
    hth = h.T @ h
    if np.linalg.cond(hth) > _MAX_CONDITION:
        return Dop(DopStatus.SINGULAR_GEOMETRY, _NAN, _NAN, _NAN)
    try:
        factor = scipy.linalg.cho_factor(hth)
    except np.linalg.LinAlgError:
        return Dop(DopStatus.SINGULAR_GEOMETRY, _NAN, _NAN, _NAN)
    cov = scipy.linalg.cho_solve(factor, np.eye(k))
    diag = np.diag(cov)
    pdop = float(np.sqrt(np.sum(diag[:3])))
    gdop = float(np.sqrt(np.sum(diag)))
    tdop = float(np.sqrt(diag[3])) if estimate_clock else _NAN
    return Dop(DopStatus.OK, pdop, gdop, tdop)


def pdop(unit_vectors: np.ndarray, estimate_clock: bool = False) -> float:
    """Position dilution of precision (NaN for too few pulsars or a singular geometry)."""
    return dilution_of_precision(unit_vectors, estimate_clock).pdop


def gdop(unit_vectors: np.ndarray) -> float:
    """Geometric dilution of precision for rows ``[n', 1]`` (NaN for fewer than four pulsars)."""
    return dilution_of_precision(unit_vectors, True).gdop
