"""The EKF's NIS gate at its threshold for one, two and three measurement rows, at the default and
another gate probability, and the ratio logged for a vector rejection.

Reference (flightnav/ekf.py module notes): NIS = y' S^-1 y is tested against the chi-square
quantile of `gate_probability` with as many degrees of freedom as measurement rows (scipy's
chi2.ppf here); a rejection with an epoch is logged as MeasCode.GATE with ratio NIS / threshold.
The NIS is placed 1e-9 relative either side of the threshold (S = 2 I exactly: H = I, P = I,
R = I, so NIS = |y|^2 / 2).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from ephemeris.timescales import MissionTime
from flightnav.ekf import NavEKF
from flightnav.status import EkfStatus, MeasCode


def _ekf(n, **kw):
    f = NavEKF(n, lambda x, t, dt: (0, x, np.eye(n)), lambda dt: np.zeros((n, n)), **kw)
    assert f.initialise(np.zeros(n), np.eye(n)) == EkfStatus.OK
    return f


@pytest.mark.parametrize("p", [None, 0.99])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_the_gate_is_the_chi_square_quantile_of_as_many_rows(p, m):
    kw = {} if p is None else {"gate_probability": p}
    g = chi2.ppf(0.997 if p is None else p, m)
    direction = np.ones(m) / np.sqrt(m)
    for scale, want in ((1 - 1e-9, EkfStatus.OK), (1 + 1e-9, EkfStatus.REJECTED_GATE)):
        f = _ekf(3, **kw)
        y = direction * np.sqrt(2.0 * g * scale)          # NIS = |y|^2 / 2 = g * scale
        if m == 1:
            st = f.update(float(y[0]), np.eye(3)[0], 1.0)
        else:
            st = f.update(y, np.eye(3)[:m], np.eye(m))
        assert st == want, (m, scale)
        assert f.nis == pytest.approx(g * scale, rel=1e-12)
        if want == EkfStatus.REJECTED_GATE:
            assert np.array_equal(f.x, np.zeros(3))          # nothing applied
        # without the gate the same measurement is applied
        f = _ekf(3, **kw)
        st = (f.update(float(y[0]), np.eye(3)[0], 1.0, gate=False) if m == 1
              else f.update(y, np.eye(3)[:m], np.eye(m), gate=False))
        assert st == EkfStatus.OK and not np.array_equal(f.x, np.zeros(3))


def test_a_vector_rejection_is_logged_with_its_ratio():
    f = _ekf(3)
    g2 = chi2.ppf(0.997, 2)
    y = np.array([4.0, 3.0])                              # NIS = 25 / 2 = 12.5
    t = MissionTime(852_076_800, 0.25)
    assert f.update(y, np.eye(3)[:2], np.eye(2), epoch=t, pulsar=1) == EkfStatus.REJECTED_GATE
    e = f.log.latest()
    assert e.size == 1 and e["code"][0] == MeasCode.GATE and e["pulsar"][0] == 1
    assert e["ratio"][0] == pytest.approx(12.5 / g2, rel=1e-12)
    assert e["nis"][0] == pytest.approx(12.5, rel=1e-12) and e["innov_m"][0] == 4.0
    assert (e["t_sec"][0], e["t_frac"][0]) == (852_076_800, 0.25)
    # no epoch: not logged
    assert f.update(y, np.eye(3)[:2], np.eye(2)) == EkfStatus.REJECTED_GATE
    assert f.log.total == 1
