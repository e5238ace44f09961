"""DwellFrame's event bookkeeping (flightnav/dwell_frame.py module notes): events pulled into the
dwell buffer while a dwell runs, drained and counted as unexpected otherwise, counted as overflow
(with RecordFlag.DWELL_OVERFLOW) beyond the buffer, which keeps the earliest; `usable_clock`
keeps the events without EventFlag.BAD (counted in n_bad_events), in time order; a cycle the
filter did not step through (`track` not in step) breaks the trajectory: the dwell is incomplete.

Reference: those rules applied by hand to small, explicit event lists.
"""

from __future__ import annotations

import numpy as np

from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.cycle_grid import CycleGrid
from flightnav.dwell_frame import SCRATCH_EVENTS, DwellFrame
from flightnav.status import EventFlag, RecordFlag


class ListSource:
    """Hands out the given events, at most `chunk` per read_events call."""

    def __init__(self, clock_ns, flags=None, chunk=10 ** 9):
        self.ev = np.zeros(len(clock_ns), dtype=itf.EVENT_DTYPE)
        self.ev["clock_ns"] = clock_ns
        if flags is not None:
            self.ev["flags"] = flags
        self.pos, self.chunk, self.calls = 0, chunk, 0

    def read_events(self, out):
        self.calls += 1
        n = min(len(out), self.ev.size - self.pos, self.chunk)
        out[:n] = self.ev[self.pos:self.pos + n]
        self.pos += n
        return n


def _frame(capacity=16):
    return DwellFrame(capacity, 4, 8, CycleGrid(MissionTime(852_076_800, 0.0), 100.0), None)


def test_events_outside_a_dwell_are_drained_and_counted_as_unexpected():
    fr = _frame()
    src = ListSource(np.arange(SCRATCH_EVENTS + 5))
    assert fr.read_events(src, observing=False) == 0
    assert fr.n_unexpected_events == SCRATCH_EVENTS + 5 and fr.n_events == 0
    assert src.pos == src.ev.size


def test_a_dwell_keeps_the_earliest_events_and_counts_the_overflow():
    fr = _frame(capacity=16)
    src = ListSource(np.arange(40) * 10)
    flags = fr.read_events(src, observing=True)
    assert fr.n_events == 16 and fr.overflow == 24
    assert flags & RecordFlag.DWELL_OVERFLOW
    assert fr.events["clock_ns"][:16].tolist() == list(range(0, 160, 10))
    assert fr.n_unexpected_events == 0
    # exactly a full buffer: no overflow, no flag
    fr = _frame(capacity=16)
    assert fr.read_events(ListSource(np.arange(16)), observing=True) == 0
    assert fr.n_events == 16 and fr.overflow == 0
    # a short read ends the cycle's reading (the driver has no more now): the rest next cycle
    fr = _frame(capacity=16)
    src = ListSource(np.arange(6), chunk=4)
    assert fr.read_events(src, observing=True) == 0 and fr.n_events == 4 and src.calls == 1
    assert fr.read_events(src, observing=True) == 0 and fr.n_events == 6
    assert fr.events["clock_ns"][:6].tolist() == list(range(6))


def test_a_driver_count_outside_the_space_is_clamped():
    class Liar:
        def __init__(self, n):
            self.n = n

        def read_events(self, out):
            return self.n

    fr = _frame(capacity=16)
    assert fr.read_events(Liar(-5), observing=True) == 0 and fr.n_events == 0
    fr.read_events(Liar(10 ** 6), observing=True)      # more than it could have written
    assert fr.n_events == 16
    fr = _frame(capacity=16)
    fr.read_events(Liar(-3), observing=False)
    assert fr.n_unexpected_events == 0


def test_usable_clock_drops_bad_events_and_sorts_the_rest():
    fr = _frame(capacity=16)
    clock = [50, 10, 40, 30, 20, 60, 5]
    flags = [0, EventFlag.BAD, 0, 2, EventFlag.BAD | 2, 0, 0]   # bit 1 is not BAD
    fr.read_events(ListSource(clock, flags), observing=True)
    m = fr.usable_clock()
    assert m == 5 and fr.clock[:5].tolist() == [5, 30, 40, 50, 60]
    assert fr.n_bad_events == 2
    fr = _frame(capacity=16)
    fr.read_events(ListSource([3, 1, 2]), observing=True)
    assert fr.usable_clock() == 3 and fr.clock[:3].tolist() == [1, 2, 3] and fr.n_bad_events == 0


def test_a_cycle_out_of_step_breaks_the_dwell_trajectory():
    class Ekf:
        x = np.zeros(8)
        P = np.eye(8)
    x = np.zeros(8)
    fr = _frame()
    fr.start(0, True, x, 0.0)
    assert not fr.broken
    fr.track(0, False, Ekf(), 0.0)
    assert fr.broken and not fr.complete()
    fr.start(4, False, x, 0.0)                 # opened with the filter not at G_k
    assert fr.broken
    fr.start(8, True, x, 0.0)                  # a new dwell starts whole
    assert not fr.broken and fr.n_events == 0 and fr.overflow == 0
