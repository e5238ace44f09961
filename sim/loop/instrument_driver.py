"""Sim-side instrument driver: the navigator's event-source port, fed by the fake instrument.

The navigator reads events through `flightnav.interfaces.EventSource.read_events(out)`: never
blocks, never allocates, returns what fits and keeps the rest queued. `QueueEventSource` is that
port over the flight side's event queue (`flightnav.event_queue`), growing on the sim side.
`SimDriver` fills the queue cycle by cycle from the fake instrument (or from a recording, in
replay), and hands each cycle's delivery to an optional recorder, so the
recording holds exactly what the flight software was offered.
"""

from __future__ import annotations

import numpy as np

from flightnav.event_queue import EventRing


class QueueEventSource(EventRing):
    """The navigator's `EventSource` port over an in-memory queue that grows on the sim side
    when a delivery needs more room (the flight-side `read_events` itself never allocates).

    Parameters
    ----------
    capacity : int
        Initial queue size in events.
    """

    def __init__(self, capacity: int = 1 << 16):
        super().__init__(capacity, grow=True)


class SimDriver(QueueEventSource):
    """The driver the closed loop hands to the navigator.

    Each cycle the loop calls `deliver(cycle, events)` with the events the instrument produced in
    that cycle's window; they are queued for the navigator and, when a recorder is attached,
    recorded against the cycle index.
    """

    def __init__(self, capacity: int = 1 << 16, recorder=None):
        super().__init__(capacity)
        self.recorder = recorder
        self.delivered = 0

    def deliver(self, cycle: int, events: np.ndarray) -> None:
        if len(events) == 0:
            return
        self.push(events)
        self.delivered += len(events)
        if self.recorder is not None:
            self.recorder.add_events(cycle, events)


class ReplayDriver(QueueEventSource):
    """Event source for replay: hands out, cycle by cycle, what a recording says was delivered.

    Parameters
    ----------
    cycles : ndarray of int64
        Delivery cycle of each recorded event (non-decreasing).
    events : ndarray of EVENT_DTYPE
    """

    def __init__(self, cycles: np.ndarray, events: np.ndarray):
        super().__init__(max(1024, len(events) // 8 + 1))
        self._cycles = np.asarray(cycles, dtype=np.int64)
        self._events = events
        if np.any(np.diff(self._cycles) < 0):
            raise ValueError("ReplayDriver: recorded event cycles are not in order")

    def deliver_cycle(self, cycle: int) -> int:
        """Queue the events recorded for `cycle`; returns how many."""
        lo = np.searchsorted(self._cycles, cycle, side="left")
        hi = np.searchsorted(self._cycles, cycle, side="right")
        if hi > lo:
            self.push(self._events[lo:hi])
        return int(hi - lo)
