"""The executive's cycle grid, and the project's one conversion between durations and cycles.

Two rules, each for its own meaning: `cycle_at_s` is the cycle in which an epoch falls (floor,
with a hair of slack so that an epoch on a boundary starts that cycle); `whole_cycles` is a
duration as a whole number of cycles (nearest: a dwell length, a cadence, a lag).
"""

from __future__ import annotations

import numpy as np

from ephemeris.timescales import MissionTime


def cycle_at_s(elapsed_s: float, cycle_s: float) -> int:
    """The cycle in which an epoch `elapsed_s` after t0 falls: floor, with 1e-9 cycle of slack so
    that an epoch on a cycle boundary (a whole number of days, say) counts as that cycle's start
    despite rounding. Also: how many whole cycles fit in a duration `elapsed_s`."""
    return int(np.floor(elapsed_s / cycle_s + 1e-9))


def whole_cycles(duration_s: float, cycle_s: float) -> int:
    """A duration as a whole number of cycles: the nearest one (a cadence, a lag)."""
    return int(round(duration_s / cycle_s))


class CycleGrid:
    """The executive's nominal TDB grid G_k = t0 + k cycle_s."""

    def __init__(self, t0, cycle_s: float):
        self.t0 = t0
        self.t0_s = float(t0.to_seconds())
        self.cycle_s = float(cycle_s)
        self.cycle_ns = int(round(cycle_s * 1e9))
        self._t0_sec = int(t0.sec)          # the parts as Python numbers: `epoch` then does the
        self._t0_frac = float(t0.frac)      # same int64 / float64 operations without numpy scalars
        # the last two epochs made: a cycle asks for G_k, G_k+1 (its window) and G_k+1 (its
        # record), then G_k+1, G_k+2; MissionTime is never altered in place, so one object serves
        self._memo = [(None, None), (None, None)]

    def epoch(self, k: int):
        """G_k as a MissionTime (exact: whole ns from t0)."""
        k = int(k)
        memo = self._memo
        for key, t in memo:
            if key == k:
                return t
        whole_s, rem_ns = divmod(k * self.cycle_ns, 1_000_000_000)
        t = MissionTime(self._t0_sec + whole_s, self._t0_frac + rem_ns * 1e-9)
        memo[0], memo[1] = memo[1], (k, t)
        return t

    def seconds(self, k: int) -> float:
        return self.t0_s + k * self.cycle_s
