"""Timing-model manager: the current timing model of each pulsar, its validity and its trust.

Per pulsar (fixed tables, sized at construction):

* the current model with its fit epoch and validity window. The window ends at the earlier of
  the upload's `valid_until` and `fit_epoch + validity` of the pulsar's kind (3 months for
  millisecond pulsars 'ms', 3 days for fast-decaying models 'fd' such as the Crab; both
  configurable). A dwell whose epoch lies outside the window is refused (MeasCode.MODEL_EXPIRED),
  as is a dwell with no model yet (MeasCode.NO_MODEL);
* pending uploads (at most `pending_capacity` per pulsar), made current at their `valid_from`
  epochs. Among several due at once the latest `valid_from` wins (ties: the one received last);
* the timing-model error variance added to the measurement, growing with the model's age at the
  dwell epoch: from the upload's own fit covariance and red-noise allowance when it carries them
  (`flightnav.upload_covariance`: sqrt(g^T C g / F0^2 + q a^3/3), F0 the uploaded model's),
  else from `model_error_s(name, age_s)` (`ephemeris.pulsars.timing_model_error_s`);
* the suspect mark. Policy: a suspect model is REFUSED (MeasCode.MODEL_SUSPECT), not
  de-weighted. A glitch moves the pulse phase by an unknown and growing amount, and a run of
  gate rejections says the model (or the filter) no longer predicts the pulse; a de-weighted
  measurement with an unknown bias would still pull the state, which one pulsar at a time cannot
  detect. A model is suspect when a glitch notice dates the glitch after the model's fit epoch
  (a model fitted after the glitch is trusted again) or after `suspect_after_rejections`
  consecutive gate rejections of its dwells. The mark clears when a new model becomes current
  or on CommandKind.CLEAR_SUSPECT.

Epochs are held as float TDB seconds since J2000 (windows are days long: 30 ns spacing is
plenty); ages are differences of those.
"""

from __future__ import annotations

import numpy as np

from flightnav import interfaces as itf
from flightnav.config import TimingConfig
from flightnav.status import MeasCode, SuspectReason, UplinkCode
from flightnav.upload_covariance import CovarianceError, checked_covariance, model_error_sigma_s


class TimingModelManager:
    """Current and pending timing models of a fixed set of pulsars.

    Parameters
    ----------
    names : sequence of str
        Pulsar names, in the navigator's index order.
    kinds : sequence of str
        'ms' (millisecond) or 'fd' (fast-decaying: Crab, young pulsars), aligned with `names`.
    config : TimingConfig
    model_error_s : callable
        ``model_error_s(index, age_s) -> float``: 1-sigma model prediction error (s) after
        `age_s` since the fit.
    """

    def __init__(self, names, kinds, config: TimingConfig, model_error_s):
        self.names = tuple(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        n = len(self.names)
        self.config = config
        self.model_error_s = model_error_s
        self.validity_s = np.array([config.validity_fd_s if k == "fd" else config.validity_ms_s
                                    for k in kinds], dtype=np.float64)
        # current model
        self.model = [None] * n
        self.has_model = np.zeros(n, dtype=bool)
        self.fit_s = np.zeros(n)
        self.valid_from_s = np.zeros(n)
        self.valid_until_s = np.zeros(n)
        self.suspect = np.zeros(n, dtype=np.uint8)
        self.consecutive_rejections = np.zeros(n, dtype=np.int32)
        self.last_glitch_s = np.full(n, -np.inf)
        self.n_applied = np.zeros(n, dtype=np.int32)
        # the current model's own error statement (has_cov False: model_error_s applies)
        self.has_cov = np.zeros(n, dtype=bool)
        self.cov = np.zeros((n, 3, 3))
        self.red_noise_q = np.zeros(n)
        self.f0_hz = np.ones(n)
        # pending uploads: fixed slots per pulsar
        cap = int(config.pending_capacity)
        self.pending_capacity = cap
        self._p_used = np.zeros((n, cap), dtype=bool)
        self._p_model = [[None] * cap for _ in range(n)]
        self._p_fit_s = np.zeros((n, cap))
        self._p_from_s = np.zeros((n, cap))
        self._p_until_s = np.zeros((n, cap))
        self._p_seq = np.zeros((n, cap), dtype=np.int64)
        self._p_has_cov = np.zeros((n, cap), dtype=bool)
        self._p_cov = np.zeros((n, cap, 3, 3))
        self._p_q = np.zeros((n, cap))
        self._seq = 0

    # -- uplink ---------------------------------------------------------------------------------
    def submit(self, upload: itf.TimingModelUpload) -> int:
        """Queue an upload until its `valid_from`; returns an UPLINK_* code."""
        i = self.index.get(upload.pulsar, -1)
        if i < 0:
            return UplinkCode.UNKNOWN_PULSAR
        try:
            fit = float(upload.fit_epoch.to_seconds())
            t_from = float(upload.valid_from.to_seconds())
            t_until = float(upload.valid_until.to_seconds())
        except (AttributeError, TypeError, ValueError):
            return UplinkCode.INVALID_WINDOW
        if not (np.isfinite(fit) and np.isfinite(t_from) and np.isfinite(t_until)
                and t_until > t_from and upload.model is not None):
            return UplinkCode.INVALID_WINDOW
        stated = upload.covariance is not None
        if stated:
            try:
                cov, q = checked_covariance(upload.covariance, upload.red_noise_q, upload.pulsar)
                f0 = float(upload.model.f0_hz)
            except (CovarianceError, AttributeError, TypeError, ValueError):
                return UplinkCode.BAD_COVARIANCE
            if not (np.isfinite(f0) and f0 > 0):
                return UplinkCode.BAD_COVARIANCE
        free = np.flatnonzero(~self._p_used[i])
        if free.size == 0:
            return UplinkCode.TABLE_FULL
        j = int(free[0])
        self._p_has_cov[i, j] = stated
        if stated:
            self._p_cov[i, j] = cov
            self._p_q[i, j] = q
        self._p_used[i, j] = True
        self._p_model[i][j] = upload.model
        self._p_fit_s[i, j] = fit
        self._p_from_s[i, j] = t_from
        self._p_until_s[i, j] = t_until
        self._seq += 1
        self._p_seq[i, j] = self._seq
        return UplinkCode.OK

    def glitch(self, notice: itf.GlitchNotice) -> int:
        """Record a glitch epoch; models fitted before it are suspect."""
        i = self.index.get(notice.pulsar, -1)
        if i < 0:
            return UplinkCode.UNKNOWN_PULSAR
        t = float(notice.epoch.to_seconds())
        self.last_glitch_s[i] = max(self.last_glitch_s[i], t)
        if self.has_model[i] and self.fit_s[i] <= self.last_glitch_s[i]:
            self.suspect[i] = SuspectReason.GLITCH
        return UplinkCode.OK

    def clear_suspect(self, name: str) -> int:
        i = self.index.get(name, -1)
        if i < 0:
            return UplinkCode.UNKNOWN_PULSAR
        self.suspect[i] = SuspectReason.NONE
        self.consecutive_rejections[i] = 0
        return UplinkCode.OK

    # -- per cycle -------------------------------------------------------------------------------
    def advance(self, t_s: float) -> bool:
        """Make current every pending upload due by TDB `t_s`; True if any was applied."""
        if not self._p_used.any():      # nothing pending (nearly every cycle): one test
            return False
        applied = False
        for i in range(len(self.names)):
            if not self._p_used[i].any():
                continue
            due = self._p_used[i] & (self._p_from_s[i] <= t_s)
            if not due.any():
                continue
            # latest valid_from wins, ties to the latest received; the others are superseded
            cand = np.flatnonzero(due)
            order = np.lexsort((self._p_seq[i, cand], self._p_from_s[i, cand]))
            j = int(cand[order[-1]])
            self.model[i] = self._p_model[i][j]
            self.fit_s[i] = self._p_fit_s[i, j]
            self.valid_from_s[i] = self._p_from_s[i, j]
            self.valid_until_s[i] = self._p_until_s[i, j]
            self.has_model[i] = True
            self.consecutive_rejections[i] = 0
            self.suspect[i] = (SuspectReason.GLITCH if self.fit_s[i] <= self.last_glitch_s[i]
                               else SuspectReason.NONE)
            self.n_applied[i] += 1
            self.has_cov[i] = self._p_has_cov[i, j]
            if self.has_cov[i]:
                self.cov[i] = self._p_cov[i, j]
                self.red_noise_q[i] = self._p_q[i, j]
                self.f0_hz[i] = float(self.model[i].f0_hz)
            for c in cand:
                self._p_used[i, c] = False
                self._p_model[i][c] = None
            applied = True
        return applied

    def check(self, i: int, t_s: float):
        """Can pulsar `i`'s model serve a dwell at TDB `t_s`?

        Returns
        -------
        code : int
            MeasCode.ACCEPTED when usable, else MeasCode.NO_MODEL / MODEL_EXPIRED / MODEL_SUSPECT.
        model : object or None
        age_s : float
            Age of the model at `t_s` (NaN without a model).
        sigma_s : float
            1-sigma timing-model error at that age (NaN when refused).
        ratio : float
            For a model outside its window: 1 plus the time outside it over the window length
            (> 1 on either side; after the window, time since its start over its length).
        """
        if not self.has_model[i]:
            return MeasCode.NO_MODEL, None, np.nan, np.nan, np.nan
        age = t_s - self.fit_s[i]
        end = min(self.valid_until_s[i], self.fit_s[i] + self.validity_s[i])
        if t_s > end or t_s < self.valid_from_s[i]:
            span = end - self.valid_from_s[i]
            outside = t_s - end if t_s > end else self.valid_from_s[i] - t_s
            ratio = 1.0 + outside / span if span > 0 else np.inf
            return MeasCode.MODEL_EXPIRED, self.model[i], age, np.nan, ratio
        if self.suspect[i] != SuspectReason.NONE:
            return MeasCode.MODEL_SUSPECT, self.model[i], age, np.nan, np.nan
        sigma = self.model_error_at(i, age)
        return MeasCode.ACCEPTED, self.model[i], age, sigma, np.nan

    def model_error_at(self, i: int, age_s: float) -> float:
        """1-sigma timing-model error (s) of pulsar `i`'s current model at age `age_s`."""
        if self.has_cov[i]:
            return model_error_sigma_s(self.cov[i], self.red_noise_q[i], self.f0_hz[i], age_s)
        return float(self.model_error_s(i, max(age_s, 0.0)))

    def report(self, i: int, code: int) -> None:
        """Outcome of a dwell that used pulsar `i`'s model: counts consecutive gate rejections."""
        if code == MeasCode.ACCEPTED:
            self.consecutive_rejections[i] = 0
        elif code == MeasCode.GATE:
            self.consecutive_rejections[i] += 1
            if (self.consecutive_rejections[i] >= self.config.suspect_after_rejections
                    and self.suspect[i] == SuspectReason.NONE):
                self.suspect[i] = SuspectReason.REJECTIONS

    def any_suspect(self) -> bool:
        return bool(self.suspect.any())
