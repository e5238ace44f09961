"""TimingModelManager.check at the exact bounds of a model's window, and the ratio it reports.

References: `check`'s docstring (ACCEPTED when usable; MODEL_EXPIRED outside the window, which
runs from the upload's valid_from to the earlier of its valid_until and fit + the class's
validity; ratio "time since the window start over the window length (> 1)"), a window including
its two end points (the code's `t > end or t < valid_from`), and RejectionLog's documentation
(flightnav/ekf.py): the ratio "is > 1 for every entry made by a violated test".
"""

from __future__ import annotations

import pytest

from flightnav.status import MeasCode
from test_timing_manager_windows import DAY_S, T0, _mgr, _upload


def _current():
    m = _mgr()
    m.submit(_upload("B1937+21", T0, T0 + 10 * DAY_S, T0 + 80 * DAY_S, "A"))
    assert m.advance(T0 + 10 * DAY_S)
    return m


def test_the_window_includes_both_ends_and_nothing_beyond():
    m = _current()
    start, end = T0 + 10 * DAY_S, T0 + 80 * DAY_S          # valid_until before fit + 90 d
    for t in (start, start + 1.0, end - 1.0, end):
        assert m.check(0, t)[0] == MeasCode.ACCEPTED, t - T0
    for t in (start - 1e-3, end + 1e-3, end + DAY_S):
        assert m.check(0, t)[0] == MeasCode.MODEL_EXPIRED, t - T0
    code, model, age, sigma, ratio = m.check(0, end + 7 * DAY_S)
    assert (code, model) == (MeasCode.MODEL_EXPIRED, "A")
    assert age == pytest.approx(87 * DAY_S) and sigma != sigma           # NaN when refused
    assert ratio == pytest.approx(77.0 / 70.0, rel=1e-12)                 # > 1
    # the class's validity (90 d for an MSP) ends the window when the upload's is longer
    m = _mgr()
    m.submit(_upload("B1937+21", T0, T0, T0 + 400 * DAY_S, "B"))
    m.advance(T0)
    assert m.check(0, T0 + 90 * DAY_S)[0] == MeasCode.ACCEPTED
    assert m.check(0, T0 + 90 * DAY_S + 1e-3)[0] == MeasCode.MODEL_EXPIRED


def test_a_check_before_the_window_reports_a_ratio_above_one():
    """Was a bug: before the model's valid_from the ratio was (t - valid_from) / span, negative,
    though check's docstring and RejectionLog's say every violated test's ratio is > 1
    (reachable in flight when an upload becomes current during a dwell, after its mid epoch).
    Reference: the window's own numbers, 1 + the time outside it over its length."""
    code, _model, _age, _sigma, ratio = _current().check(0, T0 + 5 * DAY_S)
    assert code == MeasCode.MODEL_EXPIRED
    # the window is day 10 to day 80: 5 days before it, 70 days long
    assert ratio == pytest.approx(1.0 + 5.0 / 70.0, rel=1e-12)
