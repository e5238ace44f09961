"""Timing-model manager: uploads at their epochs, validity windows, age-dependent error, suspects."""

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime
from flightnav import interfaces as itf
from flightnav.config import TimingConfig
from flightnav.status import MeasCode, SuspectReason, UplinkCode
from flightnav.timing_manager import TimingModelManager

T0 = 8.6e8          # TDB s since J2000 (2027)


def _t(s):
    return MissionTime.from_seconds(s)


def _mgr(**kw):
    cfg = TimingConfig(**kw)
    # MSP error grows like sigma_z * age; the 'fd' one much faster (test stand-in for the catalogue)
    rates = np.array([1e-14, 1e-9])
    return TimingModelManager(("B1937+21", "B0531+21"), ("ms", "fd"), cfg,
                              lambda i, age: 1e-7 + rates[i] * age)


def _upload(name, fit, start, until, model="m"):
    return itf.TimingModelUpload(name, model, _t(fit), _t(start), _t(until))


def test_upload_becomes_current_at_its_epoch_not_before():
    m = _mgr()
    assert m.submit(_upload("B1937+21", T0 - DAY_S, T0 + DAY_S, T0 + 80 * DAY_S, "A")) == UplinkCode.OK
    assert not m.advance(T0)
    assert m.check(0, T0)[0] == MeasCode.NO_MODEL
    assert m.advance(T0 + DAY_S)
    code, model, age, sigma, _ = m.check(0, T0 + 2 * DAY_S)
    assert code == MeasCode.ACCEPTED and model == "A"
    assert age == pytest.approx(3 * DAY_S)
    assert sigma == pytest.approx(1e-7 + 1e-14 * 3 * DAY_S)


def test_latest_due_upload_wins_and_supersedes_older():
    m = _mgr()
    m.submit(_upload("B1937+21", T0, T0 + 10, T0 + 50 * DAY_S, "old"))
    m.submit(_upload("B1937+21", T0 + 5, T0 + 20, T0 + 50 * DAY_S, "new"))
    assert m.advance(T0 + 30)
    assert m.check(0, T0 + 40)[1] == "new"
    assert not m._p_used.any()


def test_msp_window_three_months_crab_three_days_and_expiry_refused():
    m = _mgr()
    far = T0 + 400 * DAY_S
    m.submit(_upload("B1937+21", T0, T0, far))
    m.submit(_upload("B0531+21", T0, T0, far))
    m.advance(T0)
    assert m.check(0, T0 + 89 * DAY_S)[0] == MeasCode.ACCEPTED
    code, _, _, _, ratio = m.check(0, T0 + 91 * DAY_S)
    assert code == MeasCode.MODEL_EXPIRED and ratio > 1.0
    assert m.check(1, T0 + 2.9 * DAY_S)[0] == MeasCode.ACCEPTED
    assert m.check(1, T0 + 3.1 * DAY_S)[0] == MeasCode.MODEL_EXPIRED
    # the upload's own valid_until shortens the window further
    m2 = _mgr(validity_ms_s=90 * DAY_S)
    m2.submit(_upload("B1937+21", T0, T0, T0 + 10 * DAY_S))
    m2.advance(T0)
    assert m2.check(0, T0 + 11 * DAY_S)[0] == MeasCode.MODEL_EXPIRED


def test_model_error_grows_with_age():
    m = _mgr()
    m.submit(_upload("B0531+21", T0, T0, T0 + 3 * DAY_S))
    m.advance(T0)
    s = [m.check(1, T0 + a * DAY_S)[3] for a in (0.1, 1.0, 2.0)]
    assert s[0] < s[1] < s[2]


def test_glitch_after_fit_marks_suspect_and_new_fit_clears():
    m = _mgr()
    m.submit(_upload("B1937+21", T0, T0, T0 + 80 * DAY_S, "A"))
    m.advance(T0)
    assert m.glitch(itf.GlitchNotice("B1937+21", _t(T0 + DAY_S))) == UplinkCode.OK
    assert m.suspect[0] == SuspectReason.GLITCH
    assert m.check(0, T0 + 2 * DAY_S)[0] == MeasCode.MODEL_SUSPECT
    # a model fitted before the glitch stays suspect when it becomes current ...
    m.submit(_upload("B1937+21", T0 + 0.5 * DAY_S, T0 + 3 * DAY_S, T0 + 80 * DAY_S, "B"))
    m.advance(T0 + 3 * DAY_S)
    assert m.check(0, T0 + 3 * DAY_S)[0] == MeasCode.MODEL_SUSPECT
    # ... one fitted after it is trusted
    m.submit(_upload("B1937+21", T0 + 4 * DAY_S, T0 + 5 * DAY_S, T0 + 80 * DAY_S, "C"))
    m.advance(T0 + 5 * DAY_S)
    assert m.check(0, T0 + 5 * DAY_S)[0] == MeasCode.ACCEPTED


def test_run_of_gate_rejections_marks_suspect_and_acceptance_resets_count():
    m = _mgr(suspect_after_rejections=3)
    m.submit(_upload("B1937+21", T0, T0, T0 + 80 * DAY_S))
    m.advance(T0)
    m.report(0, MeasCode.GATE)
    m.report(0, MeasCode.GATE)
    m.report(0, MeasCode.ACCEPTED)
    m.report(0, MeasCode.GATE)
    m.report(0, MeasCode.GATE)
    assert m.suspect[0] == 0
    m.report(0, MeasCode.GATE)
    assert m.suspect[0] == SuspectReason.REJECTIONS
    assert m.check(0, T0 + DAY_S)[0] == MeasCode.MODEL_SUSPECT
    assert m.clear_suspect("B1937+21") == UplinkCode.OK
    assert m.check(0, T0 + DAY_S)[0] == MeasCode.ACCEPTED


def test_tables_are_bounded_and_bad_uploads_get_codes():
    m = _mgr(pending_capacity=2)
    assert m.submit(_upload("J9999+99", T0, T0, T0 + 1)) == UplinkCode.UNKNOWN_PULSAR
    assert m.submit(_upload("B1937+21", T0, T0 + 5, T0 + 1)) == UplinkCode.INVALID_WINDOW
    assert m.submit(_upload("B1937+21", T0, T0 + 10, T0 + 20)) == UplinkCode.OK
    assert m.submit(_upload("B1937+21", T0, T0 + 11, T0 + 20)) == UplinkCode.OK
    assert m.submit(_upload("B1937+21", T0, T0 + 12, T0 + 20)) == UplinkCode.TABLE_FULL
    m.advance(T0 + 100)
    assert m.submit(_upload("B1937+21", T0, T0 + 200, T0 + 300)) == UplinkCode.OK
