"""The information order keeps, per pulsar, the R of the last measurement a cycle's record shows.

Truth: InformationChoice.observe_record's documented rule ("after each cycle: keep the R of a
measurement that ended in it"): R = meas_r_sigma_m^2 of the record's pulsar when a dwell ended
(meas_code not NONE) with a finite positive sigma; nothing changes otherwise. The record is the
navigator's own NAV_SOLUTION record type (flightnav.interfaces).
"""

import numpy as np

from flightnav.interfaces import empty_nav_solution
from flightnav.scheduler_information import InformationChoice
from flightnav.status import MeasCode


class Nav:
    pulsars = ("a", "b", "c")
    n_filter = 9

    def __init__(self):
        self._rec = empty_nav_solution()


def test_the_last_measurements_r_is_kept_per_pulsar():
    nav = Nav()
    choice = InformationChoice(nav, max_holdoff=4)
    choice.observe_record()                       # no dwell ended: nothing kept
    assert np.all(np.isnan(choice.R))
    for code, pulsar, sigma_m in [(MeasCode.ACCEPTED, 1, 300.0), (MeasCode.GATE, 2, 2000.0),
                                  (MeasCode.ACCEPTED, 1, 250.0), (MeasCode.ACCEPTED, 0, np.nan),
                                  (MeasCode.NONE, 0, 100.0)]:
        nav._rec["meas_code"], nav._rec["meas_pulsar"] = code, pulsar
        nav._rec["meas_r_sigma_m"] = sigma_m
        choice.observe_record()
    assert np.isnan(choice.R[0, 0])
    assert choice.R[1, 0] == 250.0 ** 2 and choice.R[2, 0] == 2000.0 ** 2
