"""The covariance analysis's fast path against straightforward implementations written here.

* the schedule (`sim.analysis.lincov_schedule.schedule_events`, the scheduler consulted only
  where it can change state, the Sun read alone) against the flight scheduler stepped every
  cycle on the full onboard ephemeris, as the per-cycle loop did: the same events, exactly;
* the batched propagation (`sim.analysis.lincov_propagation.Propagation`) against the plain
  recursion P <- F P F^T + Q, S <- F S cycle by cycle, on random STMs with and without constant
  states;
* `run_lincov` against a plain per-cycle loop (the flight scheduler stepped every cycle, each
  covariance propagated on its own, the consider part S C S^T formed at every cycle); the dwell's
  update algebra (`_Context.end_dwell`) is shared, it is not what the fast path replaced.

The bound is rounding: both sides sum the same products in another association, and the
updates shrink some variances by 1e5, so a difference of a few 1e-16 of the a priori shows up
as ~1e-11 of what is left; 1e-9 of sqrt(P_ii P_jj) is far above that and far below what a wrong
schedule, a missed process noise or a wrong STM gives (1e-3 and more).
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.analysis import lincov as L
from sim.analysis.lincov_inputs import build_inputs
from sim.analysis.lincov_propagation import Propagation
from sim.analysis.lincov_schedule import (EVENT_END, EVENT_MID, EVENT_TCM, schedule_events,
                                          tcm_cycles)
from sim.scenario import schema

ROUNDING = 1e-9


def _scenario(days, **changes):
    scn = schema.load_default().replace(scenario={"days": days})
    return scn.replace(**changes) if changes else scn


def _plain_events(sched, t_s, xs, tcm_s):
    """The per-cycle loop's events: the scheduler asked at every cycle."""
    tcm = sorted(tcm_s)
    n_dwell, half = sched.n_dwell, sched.n_dwell // 2
    events, start_k, i = [], 0, 0
    for k in range(len(t_s) - 1):
        observing = sched.observing
        if observing and sched.dwell_cycle == 0:
            start_k = k
        if observing:
            if k + 1 == start_k + half:
                events.append((k + 1, EVENT_MID, -1, -1))
            sched.dwell_cycle += 1
            if sched.dwell_cycle >= n_dwell:
                events.append((k + 1, EVENT_END, int(sched.target), start_k))
        while i < len(tcm) and tcm[i] <= t_s[k + 1]:
            i += 1
            sched.abort_dwell()
            events.append((k + 1, EVENT_TCM, -1, -1))
        sched.advance(k + 1, t_s[k + 1], xs[k + 1, 0:3])
    return events


def _scheduler_state(s):
    return (s.mode, s.target, s.left, s.rr, s.dwell_cycle, s.n_sun_exclusions)


@pytest.mark.parametrize("changes, tcm_days", [
    ({}, ()),
    ({"schedule": {"sun_exclusion_deg": 90.0}}, ()),           # turns passed for the Sun
    ({"schedule": {"slew_s": 0.0}}, ()),
    # mid-dwell, on one cycle twice, before t0, after the end
    ({}, (3.3, 7.0, 7.0 + 1e-7, -1.0, 99.0)),
])
def test_schedule_events_equal_the_scheduler_stepped_every_cycle(changes, tcm_days):
    inp = build_inputs(_scenario(25.0, **changes))
    fast = L._setup(inp)
    plain = L._setup(inp, ephemeris_for_schedule=inp.ephemeris)
    tcm = [inp.t0_s + d * 86400.0 for d in tcm_days]
    got = [(e.epoch, e.kind, e.target, e.start_k)
           for e in schedule_events(fast.sched, fast.t_s, fast.xs, tcm)]
    want = _plain_events(plain.sched, plain.t_s, plain.xs, tcm)
    assert got == want
    assert _scheduler_state(fast.sched) == _scheduler_state(plain.sched)
    # the cases are what they say (a test that could not see a difference would prove nothing)
    kinds = [e[1] for e in want]
    assert kinds.count(EVENT_END) > 10
    if changes.get("schedule", {}).get("sun_exclusion_deg") == 90.0:
        assert plain.sched.n_sun_exclusions > 0
    if tcm_days:
        assert kinds.count(EVENT_TCM) == 4        # the one after the end never comes
        c = tcm_cycles(plain.t_s, tcm)              # in epoch order: -1, 3.3, 7, 7 + 1e-7 days
        assert c[0] == 0 and c[2] == c[3]


def test_sun_only_reads_the_suns_row_of_the_full_ephemeris_bit_for_bit():
    from ephemeris.onboard import OnboardEphemeris
    from sim.analysis.lincov_schedule import SunOnly

    eph = OnboardEphemeris.load_default()
    full = np.zeros((len(eph.bodies), 3))
    one = np.zeros((1, 3))
    i_sun = list(eph.bodies).index("sun")
    for t in np.linspace(eph.start_s, eph.end_s, 97):
        assert SunOnly(eph).positions_into(t, one) == eph.positions_into(t, full) == 0
        assert np.array_equal(one[0], full[i_sun])
    assert SunOnly(eph).positions_into(eph.end_s + 1.0, one) == \
        eph.positions_into(eph.end_s + 1.0, full) != 0


def _plain_propagate(F, Qs, a, b, P, S):
    P, S = P.copy(), S.copy()
    Ps, Ss = [], []
    for k in range(a, b):
        for i in range(4):
            P[i] = F[k] @ P[i] @ F[k].T + Qs[i]
        S = F[k] @ S
        Ps.append(P.copy())
        Ss.append(S.copy())
    return np.array(Ps), np.array(Ss)


@pytest.mark.parametrize("constant_states", [True, False])
def test_batched_propagation_equals_the_plain_recursion(constant_states):
    rng = np.random.default_rng(11)
    n, ns, m, K = 12, 9, 4, 40
    F = np.eye(n) + 0.05 * rng.standard_normal((K, n, n))
    Qs = np.zeros((4, n, n))
    for i in (0, 2):
        a = rng.standard_normal((ns, ns))
        Qs[i, :ns, :ns] = 1e-3 * a @ a.T
    if constant_states:
        F[:, ns:, :] = 0.0
        F[:, :, ns:] = 0.0
        F[:, ns:, ns:] = np.eye(n - ns)
    P0 = np.zeros((4, n, n))
    for i in range(4):
        a = rng.standard_normal((n, n))
        P0[i] = a @ a.T + n * np.eye(n)
    S0 = rng.standard_normal((n, m))
    starts, lengths = [0, 7, 8, 25], [7, 1, 17, 15]
    prop = Propagation(F, Qs, starts, lengths, ns)
    assert prop.n_move == (ns if constant_states else n)
    W = np.zeros((n, 5 * n + m))
    X = W[:, :5 * n].reshape(n, 5, n)
    X[:, :4] = P0.transpose(1, 0, 2)
    X[:, 4] = P0[0]                               # a fifth covariance, no process noise
    W[:, 5 * n:] = S0
    out_P, out_C = np.zeros((4, K + 1, 9, 9)), np.zeros((K + 1, 9, 9))
    out_S = np.zeros((K + 1, 9, m))
    P, S, Pc = P0, S0, P0[0].copy()
    for a, L_ in zip(starts, lengths):
        prop.run(a, a + L_, W, out_P, out_C, out_S)
        Ps, Ss = _plain_propagate(F, Qs, a, a + L_, P, S)
        Pcs = []
        for k in range(a, a + L_):
            Pc = F[k] @ Pc @ F[k].T
            Pcs.append(Pc)
        sl = slice(a + 1, a + L_ + 1)
        d = np.sqrt(np.einsum("...ii->...i", Ps[..., :ns, :ns]))
        norm = d[..., :, None] * d[..., None, :]
        got = out_P[:, sl, :ns, :ns].transpose(1, 0, 2, 3)
        assert np.max(np.abs(got - Ps[..., :ns, :ns]) / norm) < 1e-12
        dc = np.sqrt(np.einsum("...ii->...i", np.array(Pcs)[:, :ns, :ns]))
        assert np.max(np.abs(out_C[sl, :ns, :ns] - np.array(Pcs)[:, :ns, :ns])
                      / (dc[..., :, None] * dc[..., None, :])) < 1e-12
        np.testing.assert_allclose(out_S[sl, :ns], Ss[:, :ns], rtol=1e-11, atol=1e-11)
        # the full state at the interval's end, the constant rows and columns too
        d = np.sqrt(np.einsum("...ii->...i", Ps[-1]))
        assert np.max(np.abs(X[:, :4].transpose(1, 0, 2) - Ps[-1])
                      / (d[..., :, None] * d[..., None, :])) < 1e-12
        np.testing.assert_allclose(W[:, 5 * n:], Ss[-1], rtol=1e-11, atol=1e-11)
        P, S = Ps[-1], Ss[-1]


def _plain_run(inp):
    """The covariance run as a per-cycle loop: the flight scheduler asked every cycle on the
    full ephemeris, each covariance propagated on its own, S = F S + forcing per cycle, S C S^T
    formed at every cycle."""
    su = L._setup(inp, ephemeris_for_schedule=inp.ephemeris)
    n, con, ctx, t_s, xs, F, Qs, sched = su.n, su.con, su.ctx, su.t_s, su.xs, su.F, su.Qs, su.sched
    K, m = len(t_s) - 1, con.m
    P, S = su.P_init.copy(), np.zeros((n, m))
    n_dwell, half = sched.n_dwell, sched.n_dwell // 2
    tcm, i_t = sorted(su.tcm_s), 0
    dw, start_k, have_mid, phi = L._Dwell(n, m), 0, False, np.eye(n)
    rows, burns = L._Rows([]), []
    out_P, out_S = np.zeros((K + 1, 4, n, n)), np.zeros((K + 1, n, m))
    out_P[0] = P
    for k in range(K):
        observing = sched.observing
        if observing and sched.dwell_cycle == 0:
            start_k, have_mid = k, False
        for i in range(4):
            P[i] = F[k] @ P[i] @ F[k].T + Qs[i]
        S = F[k] @ S
        if su.forcing is not None:             # the ephemeris offsets' pull on the dynamics
            S[:6, con.forced0:] += su.forcing[k]
        if observing:
            if k + 1 == start_k + half:
                dw.X[:], dw.S[:], phi, have_mid = P.transpose(1, 0, 2), S, np.eye(n), True
            elif have_mid:
                phi = F[k] @ phi
            sched.dwell_cycle += 1
            if sched.dwell_cycle >= n_dwell:
                dw.start_k, dw.phi = start_k, phi
                X = np.ascontiguousarray(P.transpose(1, 0, 2))
                ctx.end_dwell(rows, k, sched.target, t_s, xs, dw, X, S)
                P = X.transpose(1, 0, 2).copy()
        while i_t < len(tcm) and tcm[i_t] <= t_s[k + 1]:
            i_t += 1
            q = L.tcm_execution_covariance(inp.config)
            P[0, 3:6, 3:6] += q
            P[1 + L.PART_PROCESS, 3:6, 3:6] += q
            sched.abort_dwell()
            burns.append((k + 1, P[0].copy(), P[1:].sum(axis=0) + S @ con.cov @ S.T))
        out_P[k + 1], out_S[k + 1] = P, S
        sched.advance(k + 1, t_s[k + 1], xs[k + 1, 0:3])
    return out_P, out_S, rows.dwells, burns


def _cov_close(got, want):
    """max |got - want| / sqrt(want_ii want_jj) over (..., r, r) covariances (a part still at
    zero, the TOA noise's before the first update, must be zero on both sides)."""
    d = np.sqrt(np.maximum(np.einsum("...ii->...i", want), 0.0))
    norm = d[..., :, None] * d[..., None, :]
    diff = np.abs(got - want)
    if np.any(diff[norm == 0] > 0):
        return np.inf
    return float(np.max(diff[norm > 0] / norm[norm > 0]))


@pytest.mark.parametrize("name, days", [("default", 40.0), ("cruise_to_mars_tcm_idealised", 70.0)])
def test_run_lincov_equals_the_plain_per_cycle_loop(name, days):
    base = schema.load_default() if name == "default" else schema.load(name)
    # the default with the ephemeris offsets as consider parameters: the forced columns of S
    inp = build_inputs(base.replace(scenario={"days": days}), ephemeris_errors=True)
    res = L.run_lincov(inp)
    P, S, dwells, burns = _plain_run(inp)
    ns = res.P_filter.shape[-1]
    assert _cov_close(res.P_filter, P[:, 0, :ns, :ns]) < ROUNDING
    assert _cov_close(res.P_random, P[:, 1:, :ns, :ns].transpose(1, 0, 2, 3)) < ROUNDING
    S_nav = S[:, :ns]
    P_true = P[:, 1:, :ns, :ns].sum(axis=1) + np.einsum("kim,mn,kjn->kij", S_nav,
                                                         res.consider_cov, S_nav)
    assert _cov_close(res.P_true, P_true) < ROUNDING
    if res.consider_cov.size:
        s_scale = np.max(np.abs(S_nav), axis=-1, keepdims=True)
        assert np.max(np.abs(res.S_nav - S_nav) / np.where(s_scale > 0, s_scale, 1)) < ROUNDING
    assert [(d.k_end, d.pulsar, d.code) for d in res.dwells] == \
        [(d.k_end, d.pulsar, d.code) for d in dwells]
    for got, want in zip(res.dwells, dwells):
        np.testing.assert_allclose([got.weight, got.r_filter_m2, got.pos_var_reduction_m2],
                                   [want.weight, want.r_filter_m2, want.pos_var_reduction_m2],
                                   rtol=ROUNDING)
    assert [b.k for b in res.burns] == [b[0] for b in burns]
    for got, (_, Pf, Pt) in zip(res.burns, burns):
        assert _cov_close(got.P_filter, Pf) < ROUNDING and _cov_close(got.P_true, Pt) < ROUNDING
    # what the cases hold (else the comparison proves little): accepted updates, consider
    # parameters on the default, TCMs on the other
    assert sum(d.code == 1 for d in dwells) > 20
    assert res.consider_cov.size > 0 if name == "default" else len(burns) == 2
    assert (len(res.forced_indices) > 0) == (name == "default")   # ephemeris offsets: realistic
