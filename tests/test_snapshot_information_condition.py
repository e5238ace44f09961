"""A snapshot whose information matrix is singular in double precision is refused as such.

Three orthogonal pulsar directions, one measured 1e9 times worse than the others: the geometry
is fine but the information matrix H' W H (built here from its definition, H the unit vectors,
W = 1 / (c P sigma)^2) has a condition number of 1.8e18, past 1 / eps of a double (4.5e15): its
weakest direction keeps no digit, so the solver must say SINGULAR_GEOMETRY rather than search
with it. With the same pulsar 1e3 times worse (condition 1.8e6) it is not refused as singular.
The condition numbers are numpy's, from the matrix as written here, not the solver's.
"""

import numpy as np
import pytest

from ephemeris.constants import C_MPS
from flightnav.snapshot import SnapshotSolver
from flightnav.status import SnapshotStatus

DIRECTIONS = np.eye(3)
PERIODS_S = np.array([0.005, 0.003, 0.004])


@pytest.mark.parametrize(("worse", "singular"), [(1e9, True), (1e3, False)])
def test_numerically_singular_information_is_singular_geometry(worse, singular):
    sigma_cycles = np.array([0.01, 0.01, 0.01 * worse])
    w = 1.0 / (C_MPS * PERIODS_S * sigma_cycles) ** 2
    cond = np.linalg.cond(DIRECTIONS.T @ (w[:, None] * DIRECTIONS))
    assert (cond > 1e17) if singular else (cond < 1e7)
    sol = SnapshotSolver().solve(DIRECTIONS, PERIODS_S, np.array([0.1, 0.2, 0.3]), sigma_cycles,
                                 np.zeros(3), np.eye(3) * 1e8, estimate_clock=False)
    assert (sol.status == SnapshotStatus.SINGULAR_GEOMETRY) is singular, sol.status
