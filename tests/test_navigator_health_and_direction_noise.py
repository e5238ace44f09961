"""Two navigator settings no other fast test varies: the coast limit (Health.COASTING) and the
pulsar-direction error carried in R when the direction states are off.

The world is the minimal one of `test_navigator_executive` (20-cycle dwells accepted at cycles
19, 40, 61). References: FilterConfig's comments (flightnav/config.py): "no accepted measurement
for longer [than coast_limit_s] -> Health.COASTING", counted from the state epoch of a record
(the end of its cycle) to that of the last accepted measurement (the start, before any); and
"added to R as (|r| POSERR)^2 if direction_error_in_r" when direction_error_states is off, none
when the angles are states: the difference of R with and without it is (|r| POSERR)^2 with |r|
the craft's estimated distance from the SSB at the measurement epoch (the record of that epoch:
no update changes the estimate during a dwell), and POSERR the catalogue's.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from flightnav.status import Health, MeasCode, RecordFlag
from test_navigator_executive import (CYCLE_S, NAMES, Source, Truth, catalogue, eph,  # noqa: F401
                                      make_nav, run)

MAS_TO_RAD = np.pi / (180.0 * 3600.0 * 1000.0)


def test_coasting_is_flagged_past_the_limit_since_the_last_accepted_measurement(eph, catalogue):
    truth = Truth(eph, 3)
    nav, _ = make_nav(eph, catalogue, truth, seed=1, filt_kw={"coast_limit_s": 5.5 * CYCLE_S})
    recs = run(nav, Source(truth), 45)
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [19, 40] and np.all(recs["meas_code"][ends] == MeasCode.ACCEPTED)
    # record k: state epoch (k + 1) cycles; last accept: 0, then 20 cycles (record 19), 41
    want = []
    for k in range(45):
        last = 0 if k < 19 else (20 if k < 40 else 41)
        want.append(Health.COASTING if (k + 1 - last) * CYCLE_S > 5.5 * CYCLE_S else Health.OK)
    assert recs["health"].tolist() == want
    assert want.count(Health.COASTING) == 14 + 15
    # the default limit (10 d) is not reached in these 45 cycles (3.1 d)
    nav, _ = make_nav(eph, catalogue, truth, seed=1)
    assert nav.config.filter.coast_limit_s == 10 * DAY_S
    assert np.all(run(nav, Source(truth), 25)["health"] == Health.OK)


def _r_sigmas(eph, catalogue, truth, **filt):
    nav, _ = make_nav(eph, catalogue, truth, seed=2, filt_kw=filt)
    recs = run(nav, Source(truth), 62)
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [19, 40, 61] and np.all(recs["meas_code"][ends] == MeasCode.ACCEPTED)
    return recs, ends


def test_the_direction_error_is_in_r_only_without_direction_states(eph, catalogue):
    truth = Truth(eph, 3)
    with_states, ends = _r_sigmas(eph, catalogue, truth)
    off, _ = _r_sigmas(eph, catalogue, truth, direction_error_states=False,
                       direction_error_in_r=False)
    in_r, _ = _r_sigmas(eph, catalogue, truth, direction_error_states=False,
                        direction_error_in_r=True)
    # the states carry it: R is the TOA and model errors alone, as with nothing carried
    assert np.array_equal(with_states["meas_r_sigma_m"][ends], off["meas_r_sigma_m"][ends])
    for j, k in enumerate(ends):
        pos_err = catalogue[NAMES[j]].pos_err_mas
        assert pos_err > 0
        extra = in_r["meas_r_sigma_m"][k] ** 2 - off["meas_r_sigma_m"][k] ** 2
        # the measurement epoch (mid-dwell) is the state epoch of record k - 10, whose estimate
        # is the one the dwell was framed with (no update during a dwell)
        mid = k - 10
        assert (in_r["t_sec"][mid], in_r["t_frac"][mid]) == (in_r["meas_t_sec"][k],
                                                             in_r["meas_t_frac"][k])
        r_mid = float(np.linalg.norm(in_r["x"][mid, :3]))
        want = (r_mid * pos_err * MAS_TO_RAD) ** 2
        # (measured agreement <= 1.6e-14 relative: the bound leaves rounding room only, so a
        # wrong mas-to-rad or radius of a few parts in 1e10 shows)
        assert abs(extra - want) <= 1e-12 * want + 1e-12 * off["meas_r_sigma_m"][k] ** 2, (j, extra, want)
