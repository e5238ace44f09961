"""Information-driven scheduler (flightnav.information_gain) against brute-force numpy.

Reference: for every candidate the full Joseph-form covariance update
``(I - K H) P (I - K H)' + K R K'`` is formed explicitly with numpy and the position-block trace
taken; the argmin over an explicit loop (first index on ties) is the expected choice. The
scheduler itself uses the closed-form trace reduction, never a full update.
"""

import math

import numpy as np
import pytest

from flightnav.information_gain import (ScheduleStatus, advance_holdoff, choose_next,
                                      observability_mask)


def _spd(rng, n, scale):
    a = rng.standard_normal((n, n)) * scale
    return a @ a.T + np.diag(scale ** 2)


def _brute(P_stack, H, R, observable):
    best = (math.inf, -1, -1)
    for i in range(H.shape[0]):
        for j in range(R.shape[1]):
            if not observable[i, j]:
                continue
            P = P_stack[j] if P_stack.ndim == 3 else P_stack
            h = H[i:i + 1]
            k = P @ h.T / (h @ P @ h.T + R[i, j])
            ikh = np.eye(P.shape[0]) - k @ h
            p_new = ikh @ P @ ikh.T + R[i, j] * (k @ k.T)
            tr = float(np.trace(p_new[:3, :3]))
            if tr < best[0] - 1e-9 * abs(tr):
                best = (tr, i, j)
    return best


@pytest.mark.parametrize("seed", range(40))
def test_matches_brute_force(seed):
    """Random 9-state covariances (per dwell length), 5 pulsars, 3 dwell lengths, random mask."""
    rng = np.random.default_rng(seed)
    n, n_p, n_d = 9, 5, 3
    scale = np.array([3e3, 3e3, 3e3, 1e-2, 1e-2, 1e-2, 1e-6, 1e-11, 1e-3])
    P = np.stack([_spd(rng, n, scale) for _ in range(n_d)]) if seed % 2 else _spd(rng, n, scale)
    H = rng.standard_normal((n_p, n)) / scale
    R = rng.uniform(0.2, 3.0, (n_p, n_d))
    obs = rng.random((n_p, n_d)) < 0.7
    obs[seed % n_p, 0] = True
    got = choose_next(P, H, R, obs, np.zeros(n_p, int), max_holdoff=100)
    tr, i, j = _brute(P, H, R, obs)
    assert got.status == ScheduleStatus.OK and not got.forced
    assert (got.pulsar, got.dwell) == (i, j)
    assert got.trace_pos_after == pytest.approx(tr, rel=1e-9)


def _geometry_case():
    """Three pulsars along x, y, z; P large along x: pulsar 0 (x) is the most informative."""
    P = np.diag([1e8, 1e6, 1e6, 1.0, 1.0, 1.0])
    H = np.zeros((3, 6))
    H[0, 0] = H[1, 1] = H[2, 2] = 1.0
    R = np.full((3, 2), 1e6)
    R[:, 1] = 2.5e5                      # the longer dwell measures better
    return P, H, R


def test_never_picks_sun_excluded_or_expired():
    """Most informative pulsar inside the Sun cone: not chosen; its model expiring before the
    long dwell ends: only the short dwell of it may be chosen."""
    P, H, R = _geometry_case()
    lengths = np.array([3600.0, 14400.0])
    t0 = 1000.0
    valid = np.full(3, 1e9)
    sun_dir = np.array([1.0, 0.05, 0.0]) / np.hypot(1.0, 0.05)
    sun_cos = H[:, :3] @ sun_dir                       # pulsar 0 is 2.9 deg from the Sun
    limit = math.cos(math.radians(10.0))
    mask = observability_mask(sun_cos, limit, valid, t0, lengths)
    assert not mask[0].any() and mask[1:].all()
    got = choose_next(P, H, R, mask, np.zeros(3, int), 5)
    assert got.status == ScheduleStatus.OK and got.pulsar != 0 and mask[got.pulsar, got.dwell]
    valid[0] = t0 + 7200.0                             # expires inside the long dwell
    mask = observability_mask(sun_cos, None, valid, t0, lengths)
    assert mask[0].tolist() == [True, False]
    got = choose_next(P, H, R, mask, np.zeros(3, int), 5)
    assert (got.pulsar, got.dwell) == (0, 0)
    rng = np.random.default_rng(1)                     # and any random mask is honoured
    for _ in range(200):
        m = rng.random((3, 2)) < 0.4
        got = choose_next(P, H, R, m, rng.integers(0, 4, 3), 3)
        assert (got.status == ScheduleStatus.NONE_OBSERVABLE) == (not m.any())
        if m.any():
            assert m[got.pulsar, got.dwell]


def test_holdoff_prevents_starvation():
    """Pulsar 0 always looks best; with max_holdoff 3 no observable pulsar waits more than 3
    dwells; without the hold-off pulsars 1 and 2 would never be observed."""
    P, H, R = _geometry_case()
    obs = np.ones((3, 2), bool)
    for holdoff, expect_all in ((3, True), (10_000, False)):
        since = np.zeros(3, int)
        seen = set()
        for _ in range(40):
            got = choose_next(P, H, R, obs, since, holdoff)
            assert got.status == ScheduleStatus.OK
            seen.add(got.pulsar)
            since = advance_holdoff(since, got.pulsar)
            assert since.max() <= (holdoff if expect_all else 40)
        assert (seen == {0, 1, 2}) == expect_all
    # a starved pulsar that is not observable cannot be forced: the best observable one is taken
    obs2 = obs.copy()
    obs2[2] = False
    got = choose_next(P, H, R, obs2, np.array([0, 0, 9]), 3)
    assert got.pulsar == 0 and not got.forced


def test_ties_none_observable_and_bad_input():
    """Identical pulsars: lowest index. Empty mask: NONE_OBSERVABLE. Bad shapes/R: BAD_INPUT."""
    P = np.eye(4)
    H = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    R = np.ones((2, 1))
    got = choose_next(P, H, R, np.ones((2, 1), bool), np.zeros(2, int), 5)
    assert (got.pulsar, got.dwell) == (0, 0)
    none = choose_next(P, H, R, np.zeros((2, 1), bool), np.zeros(2, int), 5)
    assert none.status == ScheduleStatus.NONE_OBSERVABLE and none.pulsar == -1
    assert choose_next(P, H, -R, np.ones((2, 1), bool), np.zeros(2, int), 5).status == \
        ScheduleStatus.BAD_INPUT
    assert choose_next(P, H, R, np.ones((3, 1), bool), np.zeros(2, int), 5).status == \
        ScheduleStatus.BAD_INPUT


@pytest.mark.parametrize("n_p", [2, 3, 4, 6])
def test_holdoff_bound_random_metrics(n_p):
    """Whatever the information says (random P, H each dwell), with max_holdoff = n_p - 1 and
    all pulsars observable no counter ever exceeds max_holdoff (the docstring's guarantee)."""
    rng = np.random.default_rng(100 + n_p)
    since = np.zeros(n_p, int)
    obs = np.ones((n_p, 2), bool)
    n_forced = 0
    for _ in range(300):
        P = _spd(rng, 6, np.ones(6))
        H = rng.standard_normal((n_p, 6)) * rng.uniform(0.1, 10.0, (n_p, 1))
        got = choose_next(P, H, rng.uniform(0.5, 2.0, (n_p, 2)), obs, since, n_p - 1)
        n_forced += got.forced
        since = advance_holdoff(since, got.pulsar)
        assert since.max() <= n_p - 1
    assert n_forced > 0
