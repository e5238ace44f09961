"""InformationChoice (flightnav/scheduler_information.py) on a stand-in navigator, against its
module notes worked by hand and the criterion of flightnav/information_gain.py in numpy.

References: R of a pulsar is the variance of its last measurement (meas_r_sigma_m^2 of a record
whose meas_code is not NONE, a finite positive sigma, a pulsar index in range); the candidates
are the eligible pulsars whose model is present, not suspect and valid to the dwell's end; a
pulsar never measured has no R and the first pass serves those in index order; afterwards the
choice minimises tr_pos(P) - |(P h')_pos|^2 / (h P h' + R) with h the guard row (-n on position,
+1 on c b: flightnav.measurement.guard_row); nothing observable: -1 (idle). Each choice counts
the dwells since every pulsar was last observed (0 for the chosen one).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from flightnav import interfaces as itf
from flightnav.direction_states import DirectionStates
from flightnav.scheduler_information import InformationChoice
from flightnav.status import MeasCode

N_STATE = 8


def _nav(n_hat, P):
    pulsars = [SimpleNamespace(unit_vector_icrf=n) for n in n_hat]
    n_p = len(pulsars)
    return SimpleNamespace(
        pulsars=pulsars, n_filter=N_STATE, n_state=N_STATE,
        ekf=SimpleNamespace(x=np.zeros(N_STATE), P=P),
        directions=DirectionStates(pulsars, N_STATE, estimate=False),
        timing=SimpleNamespace(has_model=np.ones(n_p, bool), suspect=np.zeros(n_p, int),
                               valid_until_s=np.full(n_p, 1e9)),
        _rec=np.zeros((), dtype=itf.NAV_SOLUTION_DTYPE))


def _record(nav, pulsar, r_sigma, code=MeasCode.ACCEPTED):
    nav._rec["meas_code"] = code
    nav._rec["meas_pulsar"] = pulsar
    nav._rec["meas_r_sigma_m"] = r_sigma


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


N_HAT = _unit([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0.2]])


def _p():
    a = np.random.default_rng(5).standard_normal((N_STATE, N_STATE))
    P = a @ a.T + np.eye(N_STATE)
    P[0, 0] += 40.0                                 # x poorly known: pulsar 0 and 3 inform it
    return P


def test_r_is_kept_only_from_measurement_records():
    nav = _nav(N_HAT, _p())
    ch = InformationChoice(nav, max_holdoff=10)
    for pulsar, sigma, code in ((1, 3.0, MeasCode.ACCEPTED), (2, 5.0, MeasCode.GATE),
                                (0, 4.0, MeasCode.NONE), (-1, 2.0, MeasCode.ACCEPTED),
                                (4, 2.0, MeasCode.ACCEPTED), (3, np.nan, MeasCode.ACCEPTED),
                                (3, 0.0, MeasCode.ACCEPTED), (3, -1.0, MeasCode.ACCEPTED)):
        _record(nav, pulsar, sigma, code)
        ch.observe_record()
    assert np.isnan(ch.R[0, 0]) and ch.R[1, 0] == 9.0 and ch.R[2, 0] == 25.0
    assert np.isnan(ch.R[3, 0])
    nav._rec = None
    ch.observe_record()                             # no record yet: nothing
    assert ch.R[1, 0] == 9.0


def test_first_the_unmeasured_in_index_order_then_the_best_information():
    P = _p()
    nav = _nav(N_HAT, P)
    ch = InformationChoice(nav, max_holdoff=10)
    eligible = np.array([True, True, True, True])
    nav.timing.suspect[2] = 1                       # pulsar 2 suspect: never a candidate
    nav.timing.valid_until_s[3] = 100.0             # pulsar 3's model ends before the dwell does
    picks = []
    for _ in range(2):
        i = ch.choose(0.0, 500.0, eligible)
        picks.append(i)
        _record(nav, i, 2.0)
        ch.observe_record()
    assert picks == [0, 1] and ch.last_observable.tolist() == [True, True, False, False]
    assert ch.since.tolist() == [1, 0, 2, 2] and ch.n_choices == 2
    # all candidates measured: the criterion, in numpy
    nav.timing.valid_until_s[3] = 1e9
    ch.R[3, 0] = 1.0                                # as if measured before
    ch.R[0, 0], ch.R[1, 0] = 0.5, 0.5

    def after(i):
        h = np.zeros(N_STATE)
        h[0:3], h[6] = -N_HAT[i], 1.0
        ph = P @ h
        return np.trace(P[:3, :3]) - ph[:3] @ ph[:3] / (h @ P @ h + ch.R[i, 0])
    want = min((0, 1, 3), key=after)
    assert ch.choose(0.0, 500.0, eligible) == want
    assert after(want) < min(after(j) for j in (0, 1, 3) if j != want)
    # not eligible (skipped / Sun): not chosen; nothing observable: idle
    eligible[want] = False
    assert ch.choose(0.0, 500.0, eligible) != want
    assert ch.choose(0.0, 500.0, np.zeros(4, bool)) == -1
    nav.timing.has_model[:] = False
    assert ch.choose(0.0, 500.0, np.ones(4, bool)) == -1
