"""Solving for the clock offset needs four pulsars: with three the snapshot is BAD_INPUT.

Three range measurements fix three unknowns; position (3) and clock offset (1) are four, so
three pulsars with `estimate_clock=True` cannot be solved (the solver's documented input
rule), while the same three with the clock known are a valid problem (not BAD_INPUT).
"""

import numpy as np

from flightnav.snapshot import SnapshotSolver
from flightnav.status import SnapshotStatus

DIRECTIONS = np.eye(3)
PERIODS_S = np.array([0.005, 0.003, 0.004])


def _solve(estimate_clock):
    return SnapshotSolver().solve(DIRECTIONS, PERIODS_S, np.array([0.1, 0.2, 0.3]),
                                  np.full(3, 0.01), np.zeros(3), np.eye(3) * 1e8,
                                  estimate_clock=estimate_clock, clock_sigma_s=1e-3)


def test_three_pulsars_cannot_solve_for_the_clock():
    assert _solve(True).status == SnapshotStatus.BAD_INPUT
    assert _solve(False).status != SnapshotStatus.BAD_INPUT
