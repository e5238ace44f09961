"""The schedule of a covariance analysis: where, along the cycles, something happens to the
covariance (a dwell's mid snapshot, a dwell's end, a TCM), found before any covariance is
propagated.

With no photons the flight scheduler (`flightnav.scheduler.Scheduler`, round robin with the Sun
exclusion, from the reference position) never sees the covariance, so its schedule is fixed by
the reference and the TCM epochs alone. It is consulted here as the covariance loop of
`sim.analysis.lincov` consulted it (dwell start, mid at `n_dwell // 2` cycles, the dwell's end
when `dwell_cycle` reaches `n_dwell`, a TCM's `abort_dwell`, `advance` at each cycle's end), but
only where it can change state: `Scheduler.advance` in a dwell or a slew with `left > 1` (and no
information order, never attached here) does nothing but `left -= 1`, so a run of such cycles
is one subtraction, and the real `advance` is called at the cycle where the mode can change, at
a TCM, and every idle cycle (where `begin_next` is tried again). The scheduler reads the Sun
through `SunOnly` (the one body it uses, at the same bits as `positions_into`, without the other
ten). `tests/test_lincov_fast.py` holds the result against the scheduler stepped every cycle on
the full ephemeris.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ephemeris.onboard import STATUS_OK, STATUS_OUTSIDE_WINDOW
from flightnav.scheduler import MODE_DWELL, MODE_IDLE

EVENT_MID, EVENT_END, EVENT_TCM = 0, 1, 2


@dataclass
class Event:
    epoch: int          # cycle epoch it acts at (at the end of cycle epoch - 1)
    kind: int           # EVENT_*
    target: int = -1    # pulsar of the dwell (EVENT_END)
    start_k: int = -1   # first cycle of the dwell (EVENT_END)


class SunOnly:
    """The onboard ephemeris as the scheduler's Sun exclusion reads it, the Sun alone: its
    `positions_into` row is `OnboardEphemeris.posvel("sun", t)`'s position, the same Clenshaw
    sums on the same series as the full `positions_into` (so the same bits, the same schedule)."""

    bodies = ("sun",)

    def __init__(self, ephemeris):
        self._ephemeris = ephemeris

    def positions_into(self, t_s: float, out) -> int:
        eph = self._ephemeris
        t_s = float(t_s)
        if not (eph.start_s <= t_s <= eph.end_s):
            return STATUS_OUTSIDE_WINDOW
        out[0] = eph.posvel("sun", t_s)[0]
        return STATUS_OK


def tcm_cycles(t_s, tcm_epochs_s) -> list:
    """The cycle k at whose end each TCM is applied: the first k with epoch <= t_s[k + 1] (none
    after the last epoch), in epoch order."""
    n_cycles = len(t_s) - 1
    out = []
    for e in sorted(float(x) for x in tcm_epochs_s):
        if n_cycles >= 1 and e <= t_s[n_cycles]:
            out.append(max(int(np.searchsorted(t_s, e, side="left")), 1) - 1)
    return out


def schedule_events(sched, t_s, xs, tcm_epochs_s) -> list:
    """[Event, ...] in the order the covariance meets them, from `sched` after its first
    `begin_next` at cycle 0; `t_s` (K + 1,) cycle epochs, `xs` (K + 1, n) reference states."""
    if sched.info is not None:
        raise ValueError("information order: the schedule depends on the covariance")
    n_cycles = len(t_s) - 1
    n_dwell, half = sched.n_dwell, sched.n_dwell // 2
    tcm = tcm_cycles(t_s, tcm_epochs_s)
    events = []
    i_tcm, start_k, k = 0, 0, 0
    while k < n_cycles:
        k_tcm = tcm[i_tcm] if i_tcm < len(tcm) else n_cycles
        last = n_cycles - 1
        if sched.mode == MODE_DWELL:
            if sched.dwell_cycle == 0:
                start_k = k
            # the dwell's end and the mode's change: the same cycle while left + dwell_cycle is
            # n_dwell (set so by `_start_dwell`, kept by one increment and one decrement a cycle)
            j = min(k + n_dwell - sched.dwell_cycle - 1, k + sched.left - 1, k_tcm, last)
            k_mid = start_k + half - 1
            if k <= k_mid <= j:
                events.append(Event(k_mid + 1, EVENT_MID))
            sched.dwell_cycle += j - k + 1
            if sched.dwell_cycle >= n_dwell:
                events.append(Event(j + 1, EVENT_END, int(sched.target), start_k))
        elif sched.mode == MODE_IDLE:
            j = k
        else:
            j = min(k + sched.left - 1, k_tcm, last)
        sched.left -= j - k            # the advances of cycles k .. j - 1: left > 1, a count down
        while i_tcm < len(tcm) and tcm[i_tcm] == j:
            events.append(Event(j + 1, EVENT_TCM))
            sched.abort_dwell()
            i_tcm += 1
        sched.advance(j + 1, t_s[j + 1], xs[j + 1, 0:3])
        k = j + 1
    return events
