"""InformationChoice.observe_record's guard, each bad record field alone.

Reference: the documented rule ("after each cycle: keep the R of a measurement that ended in
it"): R = meas_r_sigma_m^2 of the record's pulsar only when a dwell ended (meas_code not NONE),
the pulsar is one of the table's and its sigma is finite and > 0; no record: nothing.
"""

import math

import numpy as np
import pytest

from flightnav.interfaces import empty_nav_solution
from flightnav.scheduler_information import InformationChoice
from flightnav.status import MeasCode


class Nav:
    pulsars = ("a", "b", "c")
    n_filter = 9

    def __init__(self):
        self._rec = empty_nav_solution()


def _after(code=MeasCode.ACCEPTED, pulsar=1, sigma=300.0, rec=True):
    nav = Nav()
    choice = InformationChoice(nav, max_holdoff=4)
    if not rec:
        nav._rec = None
    else:
        nav._rec["meas_code"], nav._rec["meas_pulsar"] = code, pulsar
        nav._rec["meas_r_sigma_m"] = sigma
    choice.observe_record()
    return choice.R[:, 0]


@pytest.mark.parametrize("kw", [{"rec": False}, {"code": MeasCode.NONE}, {"pulsar": -1},
                                {"pulsar": 3}, {"sigma": 0.0}, {"sigma": -300.0},
                                {"sigma": math.nan}, {"sigma": math.inf}])
def test_each_bad_record_field_alone_keeps_nothing(kw):
    assert np.all(np.isnan(_after(**kw)))


@pytest.mark.parametrize("pulsar", [0, 2])
def test_a_measurement_of_the_first_or_last_pulsar_is_kept(pulsar):
    r = _after(pulsar=pulsar, sigma=1e-3)
    assert r[pulsar] == 1e-6 and np.isnan(np.delete(r, pulsar)).all()
