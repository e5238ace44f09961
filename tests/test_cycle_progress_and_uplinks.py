"""flightnav.cycle.run_cycles: progress about 200 times and at the end; uplinks at their cycle.

The contract is run_cycles' docstring: `progress(done, total)` is "called about 200 times over
the run and at its end", each uplink goes up at the start of its cycle, and a run resumed at
`k_first` does not deliver earlier uplinks again. A recording fake navigator and host stand in
for the flight objects (the loop under test only sequences them).
"""

import numpy as np
import pytest

from flightnav.cycle import run_cycles
from flightnav.interfaces import NAV_SOLUTION_DTYPE


class _Nav:
    target = 0

    def __init__(self):
        self.k = 0
        self.log = []

    def uplink(self, item):
        self.log.append(("uplink", self.k, item))

    def cycle_window(self):
        return float(self.k), float(self.k + 1)

    def step(self, source):
        self.log.append(("step", self.k))
        self.k += 1
        return np.zeros((), dtype=NAV_SOLUTION_DTYPE)


class _Host:
    def begin_cycle(self, k, target, t_start, t_end):
        pass

    def end_cycle(self, k, record):
        pass


@pytest.mark.parametrize("n_cycles", [1, 7, 399, 999, 1000, 4321])
def test_progress_is_called_about_200_times_and_at_the_end(n_cycles):
    calls = []
    run_cycles(_Nav(), n_cycles, [], _Host(), None, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (n_cycles, n_cycles)
    done = [d for d, _ in calls]
    assert done == sorted(set(done)) and all(t == n_cycles for _, t in calls)
    # every cycle below 200 cycles; above, every floor(n / 200)-th: 200 to 400 calls
    assert (len(calls) == n_cycles if n_cycles < 200 else 200 <= len(calls) <= 401)


def test_uplinks_go_up_at_the_start_of_their_cycle_and_not_again_after_a_resume():
    nav = _Nav()
    nav.k = 10
    uplinks = [(3, "old"), (10, "a"), (12, "b"), (12, "c"), (20, "late")]
    run_cycles(nav, 5, uplinks, _Host(), None, k_first=10)
    ups = [(k, item) for kind, k, *rest in nav.log if kind == "uplink" for item in rest]
    assert ups == [(10, "a"), (12, "b"), (12, "c")]
    # each before its cycle's step
    order = [e[:2] for e in nav.log]
    assert order.index(("uplink", 12)) < order.index(("step", 12))
