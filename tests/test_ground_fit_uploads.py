"""Uploads earned by the ground segment (`[uploads] source = "ground_fit"`): the fit's covariance
travels through the uplink codec to the timing-model manager, whose model-error sigma is
sqrt(g^T C g / F0^2 + q a^3 / 3), and the uploaded sigmas describe the uploaded models' real
phase errors against the truth.

References: the sigma is checked against a direct numpy evaluation of the fit's covariance with
F0 read by PINT from the shipped .par file (independent of our par reader and timing model); the
phase errors are the uploaded models (ours) against the world's truth phase, normalised by the
uploaded sigma, with the chi-square interval from scipy.stats.
"""

import json

import numpy as np
import pytest
from scipy import stats

from ephemeris.constants import DAY_S
from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import utc_to_mission
from flightnav import interfaces as itf
from flightnav.config import TimingConfig
from flightnav.load import LoadError, decode_uplink, encode_uplink, round_trip_upload
from flightnav.status import MeasCode, UplinkCode
from flightnav.timing_manager import TimingModelManager
from sim.ground import timing_fit as gs
from sim.scenario.specs import ground_spec, truth_spec
from sim.truth.pulsars import PulsarTruth

NAME = "B1821-24"
FIT = utc_to_mission("2027-01-01T00:00:00")
AGES_DAYS = (0.0, 7.5, 45.0, 89.0)


def _truth(seed=3):
    psr = get_pulsar(NAME)
    t = float(FIT.to_seconds())
    return psr, PulsarTruth(psr, np.random.default_rng(seed), t - 400 * DAY_S, t + 120 * DAY_S,
                            glitches=False)


def _upload(seed=3, red_noise=True):
    """A ground-fit upload of B1821-24 (seed 3 shows red noise in its fit: q > 0)."""
    psr, truth = _truth(seed)
    up = gs.earn_upload(psr, truth, FIT, np.random.default_rng(100 + seed), red_noise=red_noise)
    item = itf.TimingModelUpload(NAME, up.model, up.fit_epoch, up.fit_epoch + 2 * DAY_S,
                                 up.fit_epoch + 90 * DAY_S, covariance=up.covariance,
                                 red_noise_q=up.red_noise_q)
    return up, item


def _manager_with(item):
    tm = TimingModelManager([item.pulsar], ["ms"], TimingConfig(), lambda i, a: 1.0)
    assert tm.submit(item) == UplinkCode.OK
    assert tm.advance(float(item.valid_from.to_seconds()))
    return tm


def test_covariance_reaches_the_timing_manager_unchanged_through_the_codec():
    """Encoded to (TYPE, JSON), decoded, submitted and made current: the very bits of C and q."""
    up, item = _upload()
    received = decode_uplink(*encode_uplink(item))
    tm = _manager_with(received)
    assert np.array_equal(tm.cov[0], up.covariance)
    assert tm.red_noise_q[0] == up.red_noise_q
    assert np.array_equal(np.asarray(round_trip_upload(item).covariance), up.covariance)


def test_model_error_sigma_is_the_fit_covariance_at_several_ages():
    """check() returns sqrt(g^T C g / F0^2 + q a^3/3), F0 at the fit epoch from PINT's .par
    values: F0 + F1 (fit - PEPOCH) + the fit's dF0 (rtol 1e-9: F2 and rounding)."""
    from sim.truth.pint_phase import MJD_J2000_TDB, catalogue_par_path, load_pint_model

    pint_model = load_pint_model(catalogue_par_path(NAME))
    pepoch_s = (float(pint_model.PEPOCH.value) - MJD_J2000_TDB) * DAY_S
    for seed, red in ((3, True), (3, False)):
        up, item = _upload(seed, red)
        f0_pint = (float(pint_model.F0.value) + float(pint_model.F1.value)
                   * (float(up.fit_epoch.to_seconds()) - pepoch_s) + float(up.params[1]))
        assert (up.red_noise_q > 0) == red
        tm = _manager_with(decode_uplink(*encode_uplink(item)))
        for age_d in AGES_DAYS:
            age = age_d * DAY_S
            g = np.array([1.0, age, 0.5 * age * age])
            want = np.sqrt(g @ up.covariance @ g / f0_pint ** 2 + up.red_noise_q * age ** 3 / 3)
            t_s = float(up.fit_epoch.to_seconds()) + max(age, 2 * DAY_S)
            code, _, a, sigma, _ = tm.check(0, t_s)
            assert code == MeasCode.ACCEPTED
            assert sigma == pytest.approx(tm.model_error_at(0, a))
            assert tm.model_error_at(0, age) == pytest.approx(want, rel=1e-9)
            assert want > 0.0


def _doc(item, **change):
    kind, text = encode_uplink(item)
    d = json.loads(text)
    d.update(change)
    return kind, json.dumps(d)


@pytest.mark.parametrize("change, words", [
    ({"covariance": [[1.0, 0.0], [0.0, 1.0]]}, "must be 3x3"),
    ({"covariance": [[1.0] * 3] * 4}, "4 rows"),
    ({"covariance": [[1.0] * 3, [1.0] * 10 ** 5, [1.0] * 3]}, "must be 3x3"),
    ({"covariance": [[1.0, 0.0, 0.0], [0.0, float("nan"), 0.0], [0.0, 0.0, 1.0]]}, "non-finite"),
    ({"covariance": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "not symmetric"),
    ({"covariance": [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
     "not positive semi-definite"),
    ({"covariance": [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "negative variance"),
    ({"covariance": "abc"}, "not a numeric matrix"),
    ({"red_noise_q": -1e-30}, "red_noise_q must be finite and >= 0"),
    ({"red_noise_q": float("inf")}, "red_noise_q must be finite and >= 0"),
    ({"extra": 1}, "unknown key extra"),
])
def test_bad_covariances_are_refused_by_name(change, words):
    _, item = _upload()
    with pytest.raises(LoadError, match=words):
        decode_uplink(*_doc(item, **change))


def test_q_without_covariance_and_bad_in_process_upload_are_refused():
    _, item = _upload()
    d = json.loads(encode_uplink(item)[1])
    d.pop("covariance")
    with pytest.raises(LoadError, match="red_noise_q given without a covariance"):
        decode_uplink("timing_model", json.dumps(d))
    bad = itf.TimingModelUpload(NAME, item.model, item.fit_epoch, item.valid_from,
                                item.valid_until, covariance=np.eye(2))
    tm = TimingModelManager([NAME], ["ms"], TimingConfig(), lambda i, a: 1.0)
    assert tm.submit(bad) == UplinkCode.BAD_COVARIANCE


def test_ground_fit_run_uploads_are_consistent_with_their_sigma():
    """A 60-day ground_fit cruise with a 2-day upload interval (90 uploads, 3 pulsars): each
    upload's phase error against the world's truth at one random epoch of its life in the run,
    over its uploaded sigma; the sum of squares is inside the 99% chi-square interval of its
    count. (The uploads share each pulsar's red-noise realisation, so they are not strictly
    independent: an approximate check.)"""
    from sim.scenario import schema as S
    from sim.ground.uplinks import uplink_schedule
    from sim.truth.world import build_world

    scn = S.load("cruise_to_mars_ground_fit").replace(scenario={"days": 60.0},
                                                      uploads={"interval_days_ms": 2.0})
    world = build_world(truth_spec(scn))
    ups = [it for _, it in uplink_schedule(ground_spec(scn), world) if isinstance(it, itf.TimingModelUpload)]
    rng = np.random.default_rng(5)
    z = []
    for it in ups:
        item = round_trip_upload(it)                     # what the flight receives
        tm = _manager_with(item)
        t = item.valid_from + float(rng.uniform(0.0, world.t_end_s
                                                - float(item.valid_from.to_seconds())))
        _, f_up = item.model.phase(t)
        _, f_true = world.truths[item.pulsar].phase(t)
        err_s = ((float(f_up) - float(f_true) + 0.5) % 1.0 - 0.5) / float(item.model.f0_hz)
        z.append(err_s / tm.model_error_at(0, float((t - item.fit_epoch))))
    chi2 = float(np.sum(np.square(z)))
    lo, hi = stats.chi2.ppf([0.005, 0.995], len(z))
    print(f"ground_fit uploads: chi2 {chi2:.1f} for {len(z)}, 99% interval [{lo:.1f}, {hi:.1f}]")
    assert len(z) == 90
    assert lo < chi2 < hi


def test_checkpoint_keeps_the_covariance():
    """The timing table's state through the checkpoint's JSON: the same C, q and F0 back."""
    from flightnav import checkpoint as ck
    from flightnav.model_codec import model_from_text, model_to_text

    up, item = _upload()
    tm = _manager_with(item)
    state = json.loads(json.dumps(ck.timing_state(tm, model_to_text)))
    back = TimingModelManager([NAME], ["ms"], TimingConfig(), lambda i, a: 1.0)
    ck.set_timing_state(back, state, ck.parse_models(state, model_from_text))
    assert back.has_cov[0] and np.array_equal(back.cov[0], up.covariance)
    assert back.model_error_at(0, 30 * DAY_S) == tm.model_error_at(0, 30 * DAY_S)


@pytest.mark.parametrize("uploads, words", [
    ({"source": "pint"}, "uploads.source: must be one of truth_state, ground_fit"),
    ({"ground_toa_sigma_us": [0.1, 0.2]}, "2 values for 3 schedule.pulsars"),
    ({"source": "ground_fit", "fit_latency_days": 1.0}, "uploads.fit_latency_days: truth_state"),
    ({"ground_span_days_ms": 20.0}, "fewer than 4 TOAs"),
    ({"ground_latency_days_ms": -1.0}, "ground_latency_days_ms: -1.0 is out of range"),
])
def test_bad_ground_keys_are_refused_by_name(uploads, words):
    from sim.scenario import schema as S

    with pytest.raises(S.ScenarioError, match=words):
        S.load("cruise_to_mars_ground_fit").replace(uploads=uploads)


def test_red_noise_covariance_algebra_with_the_true_density():
    """Given the truth's own q (known_q), C + q C_red and q a^3/3 describe the uploads' phase
    errors: over 60 seeds of B1821-24 (random-walk FM drawn by sim.truth.pulsars on its node grid,
    a discretisation independent of the analytic covariance used by the ground), the sum of
    squared normalised errors at 0, 30 and 90 days is inside its 99% chi-square interval."""
    psr = get_pulsar(NAME)
    t = float(FIT.to_seconds())
    z = []
    for seed in range(60):
        truth = PulsarTruth(psr, np.random.default_rng(seed), t - 400 * DAY_S, t + 120 * DAY_S,
                            glitches=False)
        up = gs.earn_upload(psr, truth, FIT, np.random.default_rng(1000 + seed),
                            red_noise=True, known_q=truth.q)
        ts = up.fit_epoch + np.array([0.0, 30.0, 90.0]) * DAY_S
        _, f_up = up.model.phase(ts)
        _, f_tr = truth.phase(ts)
        z.append(((f_up - f_tr + 0.5) % 1.0 - 0.5) / psr.f0_hz / up.phase_sigma_s(ts))
    chi2 = np.sum(np.square(z), axis=0)
    lo, hi = stats.chi2.ppf([0.005, 0.995], len(z))
    print(f"known-q chi2 at 0/30/90 d: {np.round(chi2, 1)} for {len(z)} each")
    assert np.all((lo < chi2) & (chi2 < hi))


def test_a_glitch_during_the_run_gets_a_notice_and_a_fresh_fit():
    """A microglitch (dF/F 9.5e-12) put into B1821-24's truth at day 20 of a ground_fit run:
    the schedule carries a GlitchNotice dated at the glitch, sent after the next ground TOA
    (14-day cadence) plus the latency, and a fresh fit a cadence later whose fit epoch is after
    the glitch; that model's phase error against the truth (the glitch's ramp is the truth's own,
    `PulsarTruth`) 10 days later is within 4 of its uploaded sigmas, while the model uploaded
    before the glitch is off by more than 5 sigma there (so the notice is needed)."""
    from sim.scenario import schema as S
    from sim.ground.uplinks import uplink_schedule
    from sim.truth.world import build_world

    scn = S.load("cruise_to_mars_ground_fit").replace(scenario={"days": 80.0})
    world = build_world(truth_spec(scn))
    truth = world.truths[NAME]
    t_g = world.t0_s + 20.0 * DAY_S
    truth.glitches = [(t_g, 9.5e-12)]
    sched = uplink_schedule(ground_spec(scn), world)
    notices = [(c, it) for c, it in sched if isinstance(it, itf.GlitchNotice)]
    assert [it.pulsar for _, it in notices] == [NAME]
    cycle, notice = notices[0]
    assert abs(float(notice.epoch.to_seconds()) - t_g) < 1e-3
    day_sent = cycle * scn.filter.cycle_s / DAY_S
    assert 20.0 + 2.0 < day_sent <= 20.0 + 14.0 + 2.0 + scn.filter.cycle_s / DAY_S
    ups = [it for _, it in sched if isinstance(it, itf.TimingModelUpload) and it.pulsar == NAME]
    fresh = [it for it in ups if float(it.fit_epoch.to_seconds()) > t_g]
    old = [it for it in ups if float(it.fit_epoch.to_seconds()) < t_g][-1]
    assert fresh, "no fit after the glitch"
    t = fresh[0].valid_from + 10.0 * DAY_S
    _, f_true = truth.phase(t)
    for item, lim in ((round_trip_upload(fresh[0]), 4.0), (round_trip_upload(old), None)):
        _, f_up = item.model.phase(t)
        err_s = ((float(f_up) - float(f_true) + 0.5) % 1.0 - 0.5) / float(item.model.f0_hz)
        sigma = _manager_with(item).model_error_at(0, float(t - item.fit_epoch))
        print(f"fit day {(item.fit_epoch - world.t0) / DAY_S:.1f}: error {err_s * 1e6:+.2f} us, "
              f"sigma {sigma * 1e6:.2f} us")
        if lim is None:
            assert abs(err_s) > 5 * sigma
        else:
            assert abs(err_s) < lim * sigma
