"""Information-driven choice of the next pulsar, wired to the navigator (schedule order
"information"; the criterion is `flightnav.information_gain.choose_next`).

At each dwell start the candidates are the pulsars that are neither skipped nor Sun-excluded
(`flightnav.scheduler`) and whose current timing model is present, not suspect and valid to the
dwell's end (`observability_mask`). Each candidate's measurement row is the navigator's own
first-order row (`flightnav.measurement.guard_row`: -n on position along the estimated direction,
+1 on c b, plus its direction-error angle columns), with the filter's covariance P now; its R is
the variance of that pulsar's last measurement (TOA plus timing-model error, from the record).
The dwell-length set is the one configured length (a single P serves it; see flightnav.information_gain).
A pulsar never measured yet has no R: the first pass serves those in index order.
Hold-off: `ScheduleConfig.max_holdoff_dwells` (clock and direction states not starved).
"""

from __future__ import annotations

import numpy as np

from flightnav import measurement as meas
from flightnav.information_gain import (ScheduleStatus, advance_holdoff, choose_next,
                                      observability_mask)
from flightnav.status import MeasCode


class InformationChoice:
    """Chooses the next pulsar for the scheduler from the navigator's filter state."""

    def __init__(self, nav, max_holdoff: int):
        self.nav = nav
        n_p = len(nav.pulsars)
        self.max_holdoff = int(max_holdoff)
        self.H = np.zeros((n_p, nav.n_filter))
        self.R = np.full((n_p, 1), np.nan)          # m^2, last measurement's R per pulsar
        self.since = np.zeros(n_p, dtype=np.int64)  # dwells since each pulsar was observed
        self.n_choices = 0
        self.n_forced = 0                           # chosen by the hold-off rule
        self.last_observable = np.zeros(n_p, dtype=bool)

    def observe_record(self) -> None:
        """After each cycle: keep the R of a measurement that ended in it."""
        rec = getattr(self.nav, "_rec", None)
        if rec is None or int(rec["meas_code"]) == MeasCode.NONE:
            return
        i = int(rec["meas_pulsar"])
        r = float(rec["meas_r_sigma_m"])
        if 0 <= i < self.R.shape[0] and np.isfinite(r) and r > 0.0:
            self.R[i, 0] = r * r

    def observable(self, t_s: float, dwell_s: float, eligible) -> np.ndarray:
        tm = self.nav.timing
        valid_until = np.where(tm.has_model & (tm.suspect == 0), tm.valid_until_s, -np.inf)
        sun_cos = np.where(eligible, -1.0, 1.0)     # Sun and skips already folded in
        obs = observability_mask(sun_cos, 0.0, valid_until, t_s, [dwell_s])
        self.last_observable = obs[:, 0].copy()
        return obs

    def choose(self, t_s: float, dwell_s: float, eligible) -> int:
        """Pulsar index of the next dwell, or -1 (nothing observable: idle)."""
        obs = self.observable(t_s, dwell_s, eligible)
        if not obs.any():
            return -1
        unseen = np.flatnonzero(obs[:, 0] & ~np.isfinite(self.R[:, 0]))
        if unseen.size:
            i = int(unseen[0])
        else:
            i = self._best(obs)
        advance_holdoff(self.since, i, out=self.since)
        self.n_choices += 1
        return i

    def _best(self, obs) -> int:
        nav = self.nav
        x = nav.ekf.x
        for i in range(self.H.shape[0]):
            meas.guard_row(nav.directions.estimated(i, x), nav.n_state, self.H[i])
            nav.directions.fill_row(i, x[0:3], self.H[i])
        R = np.where(np.isfinite(self.R), self.R, 1.0)  # unobservable rows only (all seen here)
        ch = choose_next(nav.ekf.P, self.H, R, obs, self.since, self.max_holdoff)
        if ch.status != ScheduleStatus.OK:
            return int(np.flatnonzero(obs[:, 0])[0])
        self.n_forced += int(ch.forced)
        return int(ch.pulsar)
