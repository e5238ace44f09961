"""The dwell frame keeps each event's clock reading exactly.

Truth: the reading is int64 ns since the scenario start (docs/interfaces.md "Time"); 280 days
are 2.4e16 ns, above 2**53, where a float64 buffer would round readings to 4 ns steps.
"""

import numpy as np

from flightnav.dwell_frame import DwellFrame


def test_clock_buffer_holds_readings_past_two_to_the_53_exactly():
    frame = DwellFrame(16, 4, 9, None, None)
    readings = np.array([280 * 86_400 * 1_000_000_000 + k for k in range(1, 8)], dtype=np.int64)
    assert int(readings[0]) > 2 ** 53
    frame.clock[:7] = readings
    assert np.array_equal(frame.clock[:7], readings)
    assert np.all(np.diff(frame.clock[:7]) == 1)
