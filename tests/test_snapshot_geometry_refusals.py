"""SnapshotSolver's refusals of a geometry or prior it cannot use, each a status, never an
exception or a solution (module notes of flightnav/snapshot.py: faults are status values).

Cases, with the reason each is what the notes call it: three coplanar pulsar directions (the
normal matrix H'WH of three rows in a plane is singular: no position along the plane's normal)
-> SINGULAR_GEOMETRY; four directions in two near-duplicate pairs (every basis of three contains
a pair, so none is well conditioned, though all four together determine the position) ->
SINGULAR_GEOMETRY; a prior covariance that is not positive definite (P0 + C cannot be
factored) -> BAD_INPUT; inputs that are not numbers -> BAD_INPUT. The status names are the
members' names in lower case (flightnav.status.name_of).
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import C_MPS
from flightnav.snapshot import SnapshotSolution, SnapshotSolver
from flightnav.status import SnapshotStatus

PERIODS = np.array([0.0016, 0.0031, 0.0058, 0.0053])


def _phases(n, r):
    return (n @ r) / (C_MPS * PERIODS[:n.shape[0]])


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


R_TRUE = np.array([1.2e11, -3.0e10, 4.0e9])


def _solve(n, prior_cov=None, **kw):
    m = n.shape[0]
    cov = np.eye(3) * 1e8 if prior_cov is None else prior_cov
    return SnapshotSolver().solve(n, PERIODS[:m], _phases(n, R_TRUE), np.full(m, 1e-3),
                                  R_TRUE + 1e3, cov, estimate_clock=False, **kw)


def test_a_good_geometry_solves_and_names_its_status():
    n = _unit([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    sol = _solve(n)
    assert sol.status == SnapshotStatus.OK and sol.status_name == "ok"
    assert np.max(np.abs(sol.position_m - R_TRUE)) < 1e3


def test_coplanar_directions_are_a_singular_geometry():
    n = _unit([[1, 0, 0], [0, 1, 0], [1, 1, 0]])
    sol = _solve(n)
    assert sol.status == SnapshotStatus.SINGULAR_GEOMETRY
    assert sol.status_name == "singular_geometry" and np.all(np.isnan(sol.position_m))


def test_no_well_conditioned_basis_is_a_singular_geometry():
    e = 1e-5
    n = _unit([[1, 0, 0], [1, e, 0], [0, 0, 1], [0, e, 1]])
    assert np.linalg.cond(n.T @ n) < 1e16              # all four rows do fix the position
    for combo in ([0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]):
        assert np.linalg.cond(n[combo]) > 1e3
    assert _solve(n).status == SnapshotStatus.SINGULAR_GEOMETRY


def test_a_prior_that_is_not_positive_definite_or_inputs_not_numbers_are_bad_input():
    n = _unit([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    sol = _solve(n, prior_cov=-np.eye(3) * 1e12)
    assert sol.status == SnapshotStatus.BAD_INPUT and sol.status_name == "bad_input"
    solver = SnapshotSolver()
    for bad in ({"periods_s": ["a", "b", "c", "d"]}, {"phase_cycles": [[1, 2], [3]]},
                {"prior_position_m": "here"}):
        args = dict(unit_vectors=n, periods_s=PERIODS, phase_cycles=_phases(n, R_TRUE),
                    phase_sigma_cycles=np.full(4, 1e-3), prior_position_m=R_TRUE,
                    prior_position_cov_m2=np.eye(3) * 1e8)
        args.update(bad)
        assert solver.solve(**args, estimate_clock=False).status == SnapshotStatus.BAD_INPUT
    assert SnapshotSolution(SnapshotStatus.NO_SOLUTION).status_name == "no_solution"
