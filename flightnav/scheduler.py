"""The observation schedule: round robin (or information-driven) with skips and the Sun exclusion.

Order "information" (`ScheduleConfig.order`): the next pulsar is chosen by
`flightnav.scheduler_information.InformationChoice` (attached by the navigator) among the pulsars neither
skipped nor Sun-excluded; round robin stays the default.

Modes per cycle: DWELL (observing `target` for `n_dwell` cycles, `ScheduleConfig.dwell_cycles`),
SLEW (`n_slew` cycles after each dwell) or IDLE (suspended by command, or nothing schedulable;
the choice is retried at the next cycle). A pulsar skipped by command, or closer to the Sun than
`ScheduleConfig.sun_exclusion_deg` as seen from the estimated position at the dwell's start,
passes its turn to the next (`n_sun_exclusions`; `sun_flag` until the executive reports it).
"""

from __future__ import annotations

import math

import numpy as np

from flightnav.scheduler_information import InformationChoice

MODE_DWELL = 0
MODE_SLEW = 1
MODE_IDLE = 2


class Scheduler:
    """Round-robin dwell schedule.

    Parameters
    ----------
    schedule : ScheduleConfig
    cycle_s : float
        Executive cycle length.
    n_hat : ndarray (n_pulsars, 3)
        Catalogue directions (ICRF) for the Sun exclusion.
    ephemeris
        Onboard ephemeris (`positions_into`, `bodies`) for the Sun's position.
    """

    def __init__(self, schedule, cycle_s: float, n_hat, ephemeris):
        self.n_dwell = schedule.dwell_cycles(cycle_s)
        self.n_slew = schedule.slew_cycles(cycle_s)
        self.n_pulsars = n_hat.shape[0]
        self._n_hat = n_hat
        self._ephemeris = ephemeris
        self.mode = MODE_IDLE
        self.target = -1
        self.left = 0                   # cycles left in the current mode
        self.rr = 0                     # next pulsar of the round robin
        self.dwell_start_k = 0
        self.dwell_cycle = 0            # cycles of the current dwell already run
        self.suspended = False
        self.skip = np.zeros(self.n_pulsars, dtype=bool)
        self.order = schedule.order
        self.dwell_s = self.n_dwell * cycle_s
        self.max_holdoff = int(getattr(schedule, "max_holdoff_dwells", 4))
        self.info = None                # InformationChoice when order == "information"
        # Sun exclusion: cosine of the limit (None: no limit) and a work row of body positions
        excl = float(schedule.sun_exclusion_deg)
        self._cos_sun_limit = math.cos(math.radians(excl)) if excl > 0.0 else None
        self._bodies_m = np.zeros((len(ephemeris.bodies), 3)) if excl > 0.0 else None
        self._i_sun = list(ephemeris.bodies).index("sun") if excl > 0.0 else -1
        self._sun_u = np.zeros(3)                       # work: unit vector craft -> Sun
        self._sun_cos = np.zeros(self.n_pulsars)        # work: cos(pulsar-Sun angle) per pulsar
        self.sun_flag = False           # a turn was passed for the Sun since the last report
        self.n_sun_exclusions = 0       # turns passed because the pulsar was too near the Sun

    @property
    def observing(self) -> bool:
        return self.mode == MODE_DWELL

    @property
    def target_index(self) -> int:
        """Pulsar index observed during the next cycle, -1 when slewing or idle."""
        return self.target if self.mode == MODE_DWELL else -1

    def attach_information(self, nav) -> None:
        """Information order: choose through the navigator's covariance and measurement rows."""
        if self.order == "information":

            self.info = InformationChoice(nav, self.max_holdoff)

    def idle(self) -> None:
        self.mode, self.target, self.left = MODE_IDLE, -1, 0

    def begin_next(self, k: int, t_s: float, r_est_m) -> None:
        """Start the next dwell of the round robin at cycle k (TDB t_s, estimated position
        r_est_m), or go idle."""
        n = self.n_pulsars
        if self.suspended or self.skip.all():
            self.idle()
            return
        sun_known = self._sun_angles(t_s, r_est_m)
        if self.info is not None:
            self._begin_information(k, t_s, sun_known)
            return
        for j in range(n):
            i = (self.rr + j) % n
            if self.skip[i]:
                continue
            if sun_known and self._sun_cos[i] > self._cos_sun_limit:
                self.n_sun_exclusions += 1
                self.sun_flag = True
                continue
            break
        else:
            # every pulsar skipped or too near the Sun: idle this cycle, try again at the next
            self.idle()
            return
        self.rr = (i + 1) % n
        self._start_dwell(k, i)

    def _start_dwell(self, k: int, i: int) -> None:
        self.mode = MODE_DWELL
        self.target = i
        self.left = self.n_dwell
        self.dwell_start_k = k
        self.dwell_cycle = 0

    def _begin_information(self, k: int, t_s: float, sun_known: bool) -> None:
        sun_ok = np.ones(self.n_pulsars, dtype=bool)
        if sun_known:
            sun_ok = self._sun_cos <= self._cos_sun_limit
            if not sun_ok[~self.skip].all():
                self.n_sun_exclusions += 1
                self.sun_flag = True
        i = self.info.choose(t_s, self.dwell_s, sun_ok & ~self.skip)
        if i < 0:
            self.idle()
            return
        self._start_dwell(k, i)

    def _sun_angles(self, t_s: float, r_est_m) -> bool:
        """cos(pulsar-Sun angle) per pulsar into self._sun_cos, seen from r_est_m at t_s.
        False when there is no limit or the Sun's position is not available (outside the
        ephemeris: the propagator reports that; the schedule does not block on it)."""
        if self._cos_sun_limit is None:
            return False
        if self._ephemeris.positions_into(t_s, self._bodies_m) != 0:
            return False
        u = self._sun_u
        np.subtract(self._bodies_m[self._i_sun], r_est_m, out=u)
        u /= math.sqrt(float(u @ u))
        np.matmul(self._n_hat, u, out=self._sun_cos)
        return True

    def advance(self, k: int, t_s: float, r_est_m) -> None:
        """End of a cycle: count down the current mode; the next cycle is k."""
        if self.info is not None:
            self.info.observe_record()
        if self.mode == MODE_IDLE:
            self.begin_next(k, t_s, r_est_m)
            return
        self.left -= 1
        if self.left > 0:
            return
        if self.mode == MODE_DWELL and self.n_slew > 0:
            self.mode, self.left = MODE_SLEW, self.n_slew
            return
        self.begin_next(k, t_s, r_est_m)

    def abort_dwell(self) -> None:
        """Leave a running dwell (suspension or a skip of its pulsar): idle from now."""
        if self.mode == MODE_DWELL:
            self.mode, self.left = MODE_IDLE, 0
