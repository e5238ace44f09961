"""The truth's per-step batch of time-only terms (`sim.truth.stage_epochs`,
`TruthDynamics.announce`): the same doubles as the per-call path, and the same solution as
scipy's own DOP853, bit for bit (every run's products rest on these bits)."""

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.planets import default_de421
from sim.truth.dynamics import (TruthDynamics, TruthForceModel, _GaussMarkovPath,
                                default_positions, gauss_markov_path)

T0 = 8.5e8


@pytest.fixture(scope="module")
def start():
    re, ve = default_de421().posvel("earth", T0)
    return re + np.array([0.0, 9.3e8, 0.0]), ve + np.array([0.0, 3000.0, 0.0])


def _per_epoch(eph, ts):
    out = np.zeros((len(ts), len(eph.bodies), 3))
    for k, t in enumerate(ts.tolist()):
        assert eph.positions_into(t, out[k]) == 0
    return out


def test_de421_positions_at_is_positions_into_bit_for_bit():
    fast = default_positions()
    rng = np.random.default_rng(11)
    for _ in range(40):
        ts = rng.uniform(fast.start_s + 1.0, fast.end_s - 1.0, 15)
        assert fast.positions_at(ts).tobytes() == _per_epoch(fast, ts).tobytes()
    # a step's epochs: close together, unsorted, across a record boundary
    ts = T0 + rng.permutation(np.linspace(-3e5, 3e5, 15))
    assert fast.positions_at(ts).tobytes() == _per_epoch(fast, ts).tobytes()
    assert fast.positions_at(np.array([T0, fast.end_s + 1.0])) is None


def test_offset_positions_at_is_positions_into_bit_for_bit():
    from sim.truth.mismatch import OffsetPositions, TruthMismatch, draw_mismatch

    real = draw_mismatch(TruthMismatch(), np.random.default_rng(5), [], {})
    grav = OffsetPositions(default_positions(), real)
    ts = np.random.default_rng(12).uniform(8.5e8, 9.5e8, 200)
    assert grav.positions_at(ts).tobytes() == _per_epoch(grav, ts).tobytes()


def test_gauss_markov_at_many_is_at_floats_bit_for_bit():
    path = _GaussMarkovPath(T0, T0 + 30 * DAY_S, 3e-10, DAY_S, 10_800.0, 7)
    rng = np.random.default_rng(13)
    ts = np.concatenate([rng.uniform(path.t[0], path.t[-1], 3000), path.t,
                         [path.t[0] - 5.0, path.t[-1] + 7.0]])
    many = path.at_many(ts)
    assert many.tobytes() == np.array([path.at_floats(t) for t in ts.tolist()]).tobytes()


def test_announced_right_hand_side_is_the_per_call_one_bit_for_bit(start):
    force = TruthForceModel(constant_accel_mps2=(1e-11, -2e-11, 3e-12), gm_sigma_mps2=1e-11,
                            gm_tau_s=5 * DAY_S, gm_seed=7)
    gm = gauss_markov_path(force, T0, T0 + 30 * DAY_S)
    announced = TruthDynamics(force, t_ref_s=T0, gm_path=gm)
    per_call = TruthDynamics(force, t_ref_s=T0, gm_path=gm)
    rng = np.random.default_rng(14)
    taus = rng.uniform(0.0, 29 * DAY_S, 15)
    announced.announce(taus)
    for tau in taus:
        y = np.concatenate([start[0] + rng.normal(0, 1e9, 3), start[1] + rng.normal(0, 1e3, 3),
                            [0.0]])
        assert announced(tau, y).tobytes() == per_call(tau, y).tobytes()


class _CountingPositions:
    """DE421 positions counting the per-epoch calls (the path the announcement avoids)."""

    def __init__(self, inner, batched: bool):
        self.inner, self.n_per_epoch = inner, 0
        self.bodies, self.gm_m3s2 = inner.bodies, inner.gm_m3s2
        self.start_s, self.end_s = inner.start_s, inner.end_s
        if batched:
            self.positions_at = inner.positions_at

    def positions_into(self, t_s, out):
        self.n_per_epoch += 1
        return self.inner.positions_into(t_s, out)


def test_stage_epoch_dop853_is_scipys_dop853_bit_for_bit(start):
    """The announcing solver takes scipy's steps with scipy's numbers, and its right-hand
    sides (but the first two, before any step) use the announced batch."""
    from scipy.integrate import solve_ivp

    from sim.truth.stage_epochs import StageEpochDOP853

    force = TruthForceModel(gm_sigma_mps2=1e-11, gm_tau_s=5 * DAY_S, gm_seed=3)
    gm = gauss_markov_path(force, T0, T0 + 20 * DAY_S)
    y0 = np.concatenate([start[0], start[1], [0.0]])
    atol = np.array([1e-4] * 3 + [1e-10] * 3 + [1e-15])
    sols, ephs = [], []
    for method in ("DOP853", StageEpochDOP853):
        eph = _CountingPositions(default_positions(), batched=method != "DOP853")
        rhs = TruthDynamics(force, eph, t_ref_s=T0, gm_path=gm)
        options = {} if method == "DOP853" else {"announce": rhs.announce}
        sols.append(solve_ivp(rhs, (0.0, 20 * DAY_S), y0, method=method, rtol=1e-12,
                              atol=atol, dense_output=True, **options))
        ephs.append(eph)
    plain, staged = sols
    assert staged.t.tobytes() == plain.t.tobytes() and staged.y.tobytes() == plain.y.tobytes()
    assert all(a.F.tobytes() == b.F.tobytes()
               for a, b in zip(staged.sol.interpolants, plain.sol.interpolants))
    assert ephs[0].n_per_epoch == plain.nfev > 100
    assert ephs[1].n_per_epoch == 2            # the initial derivative and first-step guess


def test_propagate_truth_without_the_copied_step_is_the_same_trajectory(start, monkeypatch):
    """With a scipy release the copied step was not taken from (`MATCHES_SCIPY` false) the truth
    integrates with scipy's plain DOP853: the same trajectory, bit for bit."""
    import sim.truth.stage_epochs as se
    from sim.truth.dynamics import propagate_truth

    force = TruthForceModel(gm_sigma_mps2=1e-11, gm_tau_s=5 * DAY_S, gm_seed=3)
    ts = T0 + np.linspace(0.0, 10 * DAY_S, 7)
    states = []
    for matches in (True, False):
        monkeypatch.setattr(se, "MATCHES_SCIPY", matches)
        tr = propagate_truth(start[0], start[1], T0, T0 + 10 * DAY_S, force)
        r, v = tr.state(ts)
        states.append((r.tobytes(), v.tobytes(), tr.tdb_minus_tau_s(ts).tobytes()))
    assert states[0] == states[1]
