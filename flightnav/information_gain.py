"""Information-driven choice of the next pulsar and dwell length (pure functions, no I/O).

Criterion: for each candidate (pulsar i, dwell length j) the scalar EKF update with measurement
row ``H[i]`` (1 x n) and variance ``R[i, j]`` turns the predicted covariance ``P_j`` into
``P_j - P_j H' H P_j / (H P_j H' + R)``; the candidate minimising the trace of the position block
(``pos``, default states 0..2) of that matrix wins. The trace needs no matrix update:
``tr_pos(P+) = tr_pos(P) - |(P H')_pos|^2 / (H P H' + R)``.

``P`` may be one (n, n) matrix (the covariance now, or at the end of the next dwell for every
length alike) or one per dwell length (n_dwell, n, n), predicted to each candidate dwell's end:
with a single P a longer dwell always looks better (smaller R, no extra process noise), so pass
per-length predictions whenever the set holds more than one length.

Eligibility: ``observable[i, j]`` (see :func:`observability_mask`: outside the Sun exclusion cone
and timing model valid until the dwell's end). Hold-off: ``dwells_since_observed[i]`` counts the
dwells since pulsar i was last observed (0 right after it); no observable pulsar may reach more
than ``max_holdoff``. The best candidate is taken when, after it, the other observable pulsars can
still all be served in time (sorted by decreasing count, the k-th must satisfy
``count + k <= max_holdoff``: earliest-deadline order); otherwise the choice is forced to the
most-starved observable pulsar(s), its best dwell. From all-zero counters this keeps every
observable pulsar within ``max_holdoff`` whenever ``max_holdoff >= n_observable - 1``, so the
clock and direction-error states each pulsar feeds are not starved.

Ties (metrics equal within 1e-12 relative): the lowest (pulsar, dwell) index, so the choice is
deterministic.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np

TIE_RTOL = 1e-12
POSITION_STATES = slice(0, 3)


class ScheduleStatus(IntEnum):
    OK = 0
    NONE_OBSERVABLE = 1   # no (pulsar, dwell) candidate is observable: nothing chosen
    BAD_INPUT = 2         # shapes, non-finite values, R <= 0


class ScheduleChoice(NamedTuple):
    status: ScheduleStatus
    pulsar: int              # -1 unless OK
    dwell: int               # index into the dwell-length set, -1 unless OK
    trace_pos_after: float   # predicted tr_pos(P+) of the choice (m^2), NaN unless OK
    forced: bool             # chosen by the hold-off rule


_NONE = (-1, -1, math.nan, False)


def observability_mask(sun_cos, sun_limit_cos, model_valid_until_s, t_start_s, dwell_lengths_s):
    """(n_pulsar, n_dwell) bool: pulsar outside the Sun cone and its model valid to the dwell end.

    ``sun_cos[i]``: cos(angle pulsar i - Sun) seen from the craft; a pulsar is excluded when it
    exceeds ``sun_limit_cos`` (None: no exclusion). ``model_valid_until_s[i]``: end of validity
    (TDB s) of pulsar i's timing model; ``dwell_lengths_s``: the stated set of dwell lengths.
    """
    sun_cos = np.asarray(sun_cos, dtype=float)
    valid = np.asarray(model_valid_until_s, dtype=float)
    lengths = np.asarray(dwell_lengths_s, dtype=float)
    sun_ok = np.ones(sun_cos.shape, bool) if sun_limit_cos is None else sun_cos <= sun_limit_cos
    ends = t_start_s + lengths
    return sun_ok[:, None] & (ends[None, :] <= valid[:, None])


def choose_next(P, H, R, observable, dwells_since_observed, max_holdoff: int,
                pos=POSITION_STATES) -> ScheduleChoice:
    """Best next (pulsar, dwell) by the module's criterion.

    Parameters
    ----------
    P : ndarray (n, n) or (n_dwell, n, n)
        Predicted covariance (shared, or per dwell length).
    H : ndarray (n_pulsar, n)
        Measurement row of each pulsar.
    R : ndarray (n_pulsar, n_dwell)
        Measurement variance of pulsar i after a dwell of length j (same units as H P H').
    observable : ndarray (n_pulsar, n_dwell) of bool
    dwells_since_observed : ndarray (n_pulsar,) of int
    max_holdoff : int
        Largest number of dwells an observable pulsar may go unobserved (>= 1).
    """
    H = np.asarray(H, dtype=float)
    R = np.asarray(R, dtype=float)
    P = np.asarray(P, dtype=float)
    obs = np.asarray(observable, dtype=bool)
    since = np.asarray(dwells_since_observed)
    if H.ndim != 2 or R.ndim != 2 or R.shape[0] != H.shape[0]:
        return ScheduleChoice(ScheduleStatus.BAD_INPUT, *_NONE)
    n_p, n = H.shape
    n_d = R.shape[1]
    if P.shape == (n, n):
        P = P[None, :, :]
    if (P.shape not in ((1, n, n), (n_d, n, n)) or obs.shape != (n_p, n_d)
            or since.shape != (n_p,) or int(max_holdoff) < 1):
        return ScheduleChoice(ScheduleStatus.BAD_INPUT, *_NONE)
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(H)) and np.all(np.isfinite(R))
            and np.all(R > 0.0)):
        return ScheduleChoice(ScheduleStatus.BAD_INPUT, *_NONE)
    candidates = obs.copy()
    if not candidates.any():
        return ScheduleChoice(ScheduleStatus.NONE_OBSERVABLE, *_NONE)
    # PH'[j, i, :] = P_j H_i'; innovation variance S[j, i] = H_i P_j H_i' + R[i, j]
    # (m = 1 or n_dwell rows broadcast against R's n_dwell columns)
    ph = np.einsum("jab,ib->jia", P, H)                          # (m, n_p, n)
    s = np.einsum("ia,jia->ji", H, ph) + R.T                     # (n_d, n_p)
    gain = np.sum(ph[:, :, pos] ** 2, axis=2)                    # (m, n_p)
    tr_prior = np.trace(P[:, pos, pos], axis1=1, axis2=2)         # (m,)
    if not np.all(s > 0.0):                                      # P not positive semi-definite
        return ScheduleChoice(ScheduleStatus.BAD_INPUT, *_NONE)
    after = (tr_prior[:, None] - gain / s).T                     # (n_p, n_d)
    i, j = _best(after, candidates)
    any_obs = candidates.any(axis=1)
    forced = not _deadlines_met(since, any_obs, i, int(max_holdoff))
    if forced:
        worst = np.max(np.where(any_obs, since, np.iinfo(np.int64).min))
        i, j = _best(after, candidates & (any_obs & (since == worst))[:, None])
    return ScheduleChoice(ScheduleStatus.OK, i, j, float(after[i, j]), forced)


def _best(after, candidates):
    """(i, j) of the smallest ``after`` among ``candidates``; ties to the lowest flat index."""
    metric = np.where(candidates, after, np.inf)
    best = float(np.min(metric))
    ties = candidates & (metric <= best + TIE_RTOL * abs(best))
    flat = int(np.flatnonzero(ties.reshape(-1))[0])
    return divmod(flat, after.shape[1])


def _deadlines_met(since, any_obs, chosen, max_holdoff) -> bool:
    """After serving ``chosen`` now, can every other observable pulsar still be served in time?"""
    others = np.sort(since[any_obs & (np.arange(since.size) != chosen)])[::-1]
    return bool(np.all(others + np.arange(1, others.size + 1) <= max_holdoff))


def advance_holdoff(dwells_since_observed, chosen: int, out=None):
    """Counters after a dwell on pulsar ``chosen``: its counter 0, every other one + 1."""
    since = np.asarray(dwells_since_observed)
    res = since + 1 if out is None else np.add(since, 1, out=out)
    if 0 <= chosen < res.shape[0]:
        res[chosen] = 0
    return res
