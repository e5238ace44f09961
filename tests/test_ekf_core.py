"""NavEKF: Joseph-form gated updates, delayed-epoch updates and fault statuses (linear model)."""

import numpy as np
import pytest

from ephemeris.timescales import MissionTime
from flightnav import ekf as E
from flightnav.status import EkfStatus, MeasCode


def _random_spd(rng, n, scale=1.0):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + n * np.eye(n))


def _linear_model(n, rng, q_scale=1e-3):
    """A fixed linear system: x_k+1 = F x_k (+ noise of covariance Q)."""
    F = np.eye(n) + 0.05 * rng.normal(size=(n, n))
    Q = _random_spd(rng, n, q_scale)

    def propagate(x, t_s, dt_s):
        return 0, F @ x, F

    def process_noise(dt_s):
        return Q

    return F, Q, propagate, process_noise


def _filter(n=6, seed=0):
    rng = np.random.default_rng(seed)
    F, Q, prop, qn = _linear_model(n, rng)
    f = E.NavEKF(n, prop, qn, gate_probability=0.997)
    x0 = rng.normal(size=n)
    P0 = _random_spd(rng, n)
    assert f.initialise(x0, P0) == EkfStatus.OK
    return f, rng, F, Q


def test_sequential_scalar_updates_equal_joint_update():
    # Uncorrelated measurements: m scalar updates in sequence equal one joint update.
    f1, rng, _, _ = _filter(n=6, seed=1)
    f2, _, _, _ = _filter(n=6, seed=1)
    m = 4
    H = rng.normal(size=(m, 6))
    r = rng.uniform(0.5, 2.0, size=m)
    z = rng.normal(size=m)
    for i in range(m):
        assert f1.update(z[i], H[i], r[i], hx=H[i] @ f1.x, gate=False) == EkfStatus.OK
    assert f2.update(z, H, np.diag(r), hx=H @ f2.x, gate=False) == EkfStatus.OK
    np.testing.assert_allclose(f1.x, f2.x, rtol=0, atol=1e-12 * np.abs(f2.x).max())
    np.testing.assert_allclose(f1.P, f2.P, rtol=0, atol=1e-12 * np.abs(f2.P).max())


def test_joseph_form_agrees_with_standard_form_and_is_symmetric():
    f, rng, _, _ = _filter(n=8, seed=2)
    h = rng.normal(size=8)
    r = 0.7
    P = f.P.copy()
    S = h @ P @ h + r
    K = P @ h / S
    P_std = P - np.outer(K, h @ P)
    assert f.update(0.3, h, r, gate=False) == EkfStatus.OK
    np.testing.assert_allclose(f.P, P_std, rtol=0, atol=1e-12 * np.abs(P).max())
    assert np.array_equal(f.P, f.P.T)
    assert f.S[0, 0] == pytest.approx(S, rel=1e-14)
    np.testing.assert_allclose(f.K[:, 0], K, rtol=1e-13)


def test_covariance_shrinks_along_h_and_nowhere_grows():
    f, rng, _, _ = _filter(n=8, seed=3)
    h = rng.normal(size=8)
    r = 0.1
    var_before = h @ f.P @ h
    P_before = f.P.copy()
    assert f.update(0.0, h, r, gate=False) == EkfStatus.OK
    var_after = h @ f.P @ h
    # scalar information: posterior variance along h is prior * r / (prior + r)
    assert var_after == pytest.approx(var_before * r / (var_before + r), rel=1e-10)
    assert np.linalg.eigvalsh(P_before - f.P).min() > -1e-12 * np.abs(P_before).max()


def test_gate_rejects_ten_sigma_outlier_and_records_it():
    f, rng, _, _ = _filter(n=8, seed=4)
    h = rng.normal(size=8)
    r = 1.0
    s = h @ f.P @ h + r
    x_before, P_before = f.x.copy(), f.P.copy()
    epoch = MissionTime(800_000_000, 0.25)
    status = f.update(10.0 * np.sqrt(s), h, r, epoch=epoch, pulsar=2)
    assert status == EkfStatus.REJECTED_GATE
    assert f.nis == pytest.approx(100.0, rel=1e-12)
    assert np.array_equal(f.x, x_before) and np.array_equal(f.P, P_before)
    assert f.log.total == 1
    e = f.log.latest()[0]
    assert e["code"] == MeasCode.GATE and e["pulsar"] == 2
    assert e["t_sec"] == 800_000_000 and e["t_frac"] == 0.25
    assert e["ratio"] == pytest.approx(100.0 / f.gate_threshold)
    assert f.gate_threshold == pytest.approx(8.807, abs=1e-3)     # chi2(1) at 99.7 %
    # a 2-sigma measurement passes the same gate
    assert f.update(2.0 * np.sqrt(s), h, r) == EkfStatus.OK


def test_rejection_log_is_a_bounded_ring():
    log = E.RejectionLog(4)
    for i in range(10):
        log.record(MissionTime(i, 0.0), i, MeasCode.CYCLE_AMBIGUITY, 1.0 + i)
    held = log.latest()
    assert len(held) == 4 and log.total == 10
    assert list(held["t_sec"]) == [6, 7, 8, 9]
    assert log.by_code[MeasCode.CYCLE_AMBIGUITY] == 10
    assert log.entries.shape == (4,)


def test_non_pd_covariance_detected():
    f, rng, _, _ = _filter(n=4, seed=5)
    bad = np.diag([1.0, 1.0, -1e-3, 1.0])
    assert f.initialise(np.zeros(4), bad) == EkfStatus.NOT_PD
    # an update with a negative noise variance that drives P indefinite is refused, prior kept
    f2, rng, _, _ = _filter(n=4, seed=6)
    h = np.array([1.0, 0.0, 0.0, 0.0])
    x0, P0 = f2.x.copy(), f2.P.copy()
    status = f2.update(0.0, h, -0.999 * P0[0, 0], gate=False)
    assert status == EkfStatus.BAD_INPUT
    assert np.array_equal(f2.P, P0) and np.array_equal(f2.x, x0)
    # S not PD for a vector update with an indefinite R
    Hm = np.eye(4)[:2]
    status = f2.update(np.zeros(2), Hm, np.diag([-1e6, 1.0]), hx=Hm @ f2.x, gate=False)
    assert status == EkfStatus.S_NOT_PD
    assert np.array_equal(f2.P, P0)


def test_propagation_failure_leaves_state_untouched():
    f, rng, F, Q = _filter(n=4, seed=7)
    x0, P0 = f.x.copy(), f.P.copy()
    f.propagate = lambda x, t, dt: (2, x, F)
    assert f.predict(0.0, 60.0) == EkfStatus.PROPAGATION_FAILED
    assert np.array_equal(f.x, x0) and np.array_equal(f.P, P0)
    f.propagate = lambda x, t, dt: (0, x * np.nan, F)
    assert f.predict(0.0, 60.0) == EkfStatus.PROPAGATION_FAILED
    assert np.array_equal(f.x, x0)


def test_predict_is_F_P_Ft_plus_Q():
    f, rng, F, Q = _filter(n=5, seed=8)
    P0, x0 = f.P.copy(), f.x.copy()
    assert f.predict(0.0, 1.0) == EkfStatus.OK
    np.testing.assert_allclose(f.P, F @ P0 @ F.T + Q, rtol=1e-13)
    np.testing.assert_allclose(f.x, F @ x0, rtol=1e-14)
    assert np.array_equal(f.P_prior, f.P) and np.array_equal(f.F, F)


def test_delayed_update_equals_update_at_epoch_then_repropagate():
    # Linear system with process noise: updating at the old epoch and re-propagating must equal
    # the delayed update through Phi and the snapshot covariance, to rounding.
    fa, rng, F, Q = _filter(n=6, seed=9)
    fb, _, _, _ = _filter(n=6, seed=9)
    h = rng.normal(size=6)
    r, z = 0.5, 0.8
    # filter A: snapshot at m, propagate 5 steps, delayed update
    x_m, P_m = fa.x.copy(), fa.P.copy()
    Phi = np.eye(6)
    for _ in range(5):
        assert fa.predict(0.0, 1.0) == EkfStatus.OK
        Phi = fa.F @ Phi
    assert fa.update(z, h, r, hx=h @ x_m, gate=False, P_ref=P_m, Phi=Phi) == EkfStatus.OK
    # filter B: update at m, then propagate
    assert fb.update(z, h, r, hx=h @ fb.x, gate=False) == EkfStatus.OK
    for _ in range(5):
        assert fb.predict(0.0, 1.0) == EkfStatus.OK
    np.testing.assert_allclose(fa.x, fb.x, rtol=0, atol=1e-12 * np.abs(fb.x).max())
    np.testing.assert_allclose(fa.P, fb.P, rtol=0, atol=1e-12 * np.abs(fb.P).max())


def test_same_inputs_bit_identical():
    runs = []
    for _ in range(2):
        f, rng, _, _ = _filter(n=8, seed=10)
        for k in range(20):
            f.predict(0.0, 1.0)
            h = rng.normal(size=8)
            f.update(rng.normal(), h, 1.0, hx=h @ f.x)
        runs.append((f.x.tobytes(), f.P.tobytes()))
    assert runs[0] == runs[1]


def test_non_pd_propagated_covariance_is_repaired_and_reported():
    f, rng, F, Q = _filter(n=4, seed=12)
    # an STM that makes F P F' singular (rank 1) and Q = 0: not positive definite
    bad = np.zeros((4, 4))
    bad[:, 0] = 1.0
    f.propagate = lambda x, t, dt: (0, x, bad)
    f.process_noise = lambda dt: np.zeros((4, 4))
    assert f.predict(0.0, 1.0) == EkfStatus.NOT_PD
    assert E.is_positive_definite(f.P)
    assert np.count_nonzero(f.P - np.diag(np.diagonal(f.P))) == 0
    assert np.all(np.diagonal(f.P) > 0)


@pytest.mark.filterwarnings("error")            # a status, silently: no RuntimeWarning
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_stm_or_state_entry_anywhere_is_a_propagation_failure(bad):
    # every entry of the STM and of the new state, also with a covariance of uncorrelated,
    # widely scaled states
    n = 5
    for P0 in (None, np.diag(10.0 ** np.arange(-6, 9, 3.0))):
        f, rng, F, Q = _filter(n=n, seed=11)
        if P0 is not None:
            assert f.initialise(f.x, P0) == EkfStatus.OK
        x0, P_before, Q_before = f.x.copy(), f.P.copy(), f.Q.copy()
        for i in range(n):
            for j in range(n):
                G = F.copy()
                G[i, j] = bad
                f.propagate = lambda x, t, dt, G=G: (0, F @ x, G)
                assert f.predict(0.0, 60.0) == EkfStatus.PROPAGATION_FAILED
                assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P_before.tobytes()
                assert f.Q.tobytes() == Q_before.tobytes()
            y = F @ x0
            y[i] = bad
            f.propagate = lambda x, t, dt, y=y: (0, y, F)
            assert f.predict(0.0, 60.0) == EkfStatus.PROPAGATION_FAILED
            assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P_before.tobytes()
        # and a finite one afterwards is accepted
        f.propagate = lambda x, t, dt: (0, F @ x, F)
        assert f.predict(0.0, 60.0) == EkfStatus.OK


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_measurement_row_entry_anywhere_is_bad_input(bad):
    # also against a reference covariance with a state of no uncertainty at all
    n = 5
    for delayed in (False, True):
        f, rng, F, Q = _filter(n=n, seed=12)
        P = f.P.copy()
        P[2, :] = 0.0
        P[:, 2] = 0.0
        P_ref = P if delayed else None
        Phi = F if delayed else None
        x0, P0 = f.x.copy(), f.P.copy()
        for i in range(n):
            h = rng.normal(size=n)
            h[i] = bad
            st = f.update(1.0, h, 1.0, hx=0.0, gate=False, P_ref=P_ref, Phi=Phi)
            assert st == EkfStatus.BAD_INPUT
            assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P0.tobytes()


@pytest.mark.filterwarnings("error")
def test_finite_test_as_dot_with_zeros_equals_isfinite():
    rng = np.random.default_rng(5)
    zeros = np.zeros(81)
    for _ in range(2000):
        a = rng.normal(size=81) * 10.0 ** rng.uniform(-300, 300, 81)
        for _ in range(int(rng.integers(0, 4))):
            a[rng.integers(0, 81)] = rng.choice([np.nan, np.inf, -np.inf, 1.7e308, -0.0, 5e-324])
        assert (E._DDOT(a, zeros) == 0.0) == bool(np.all(np.isfinite(a)))
        P = a.reshape(9, 9)
        assert E._positive_definite(P) == (bool(np.all(np.isfinite(a)))
                                           and E.is_positive_definite(P))


def test_scalar_update_after_a_vector_update_uses_its_own_buffers():
    f, rng, F, Q = _filter(n=4, seed=13)
    g, _, _, _ = _filter(n=4, seed=13)
    Hm = rng.normal(size=(2, 4))
    for filt in (f, g):
        assert filt.update(Hm @ filt.x + 0.1, Hm, np.eye(2), hx=Hm @ filt.x) == EkfStatus.OK
    h = rng.normal(size=4)
    assert f.update(0.3, h, 2.0, hx=float(h @ f.x)) == EkfStatus.OK
    assert f.H.shape == (1, 4) and f.K.shape == (4, 1) and f.S.shape == (1, 1)
    # the same as a vector update with one row
    assert g.update(np.array([0.3]), h[None, :], np.array([[2.0]]),
                    hx=np.array([float(h @ g.x)])) == EkfStatus.OK
    np.testing.assert_allclose(f.x, g.x, rtol=1e-12)
    np.testing.assert_allclose(f.P, g.P, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f.K, g.K, rtol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("where", ["z", "H", "R", "hx"])
def test_vector_update_with_a_non_finite_input_is_refused_and_leaves_the_state(where, bad):
    # reference: the update's contract (BAD_INPUT, prior kept) for any non-finite z, H, R or hx,
    # here on the vector path (2 measurements), each array spoiled alone
    f, rng, F, Q = _filter(n=6, seed=21)
    x0, P0 = f.x.copy(), f.P.copy()
    args = {"z": rng.normal(size=2), "H": rng.normal(size=(2, 6)), "R": np.eye(2),
            "hx": np.zeros(2)}
    spoiled = args[where].copy()
    spoiled.flat[1] = bad
    args[where] = spoiled
    st = f.update(args["z"], args["H"], args["R"], hx=args["hx"], gate=False)
    assert st == EkfStatus.BAD_INPUT
    assert f.x.tobytes() == x0.tobytes() and f.P.tobytes() == P0.tobytes()
