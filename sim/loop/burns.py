"""The truth's side of the flight software's burns, during a closed-loop run.

Onboard TCMs depend on the navigation estimate, so the truth cannot be propagated once before the
run. It is propagated segment by segment instead: the world's trajectory becomes a
`SplicedTrajectory`; when the navigator reports a burn (`Navigator.burns.take_commanded()`, the
thrusters' command, read by the cycle host after the cycle in which it happened), the executed
delta-v is drawn from the commanded one (`sim.truth.burn_execution.draw_executed_dv`, seed stream
"manoeuvre_execution"), the true state at the burn epoch gets it, and the truth is re-propagated
from there to the end of the world's arc (same forces, same unmodelled-acceleration path, the
scenario's own truth manoeuvres after the epoch). The photon source drops its pre-generated
dwell so that no photon after the burn comes from the old arc.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sim.truth.burn_execution import ExecutionErrorModel, draw_executed_dv
from sim.truth.dynamics import propagate_truth
from sim.truth.seeds import stream
from sim.truth.spec import TruthSpec


class SplicedTrajectory:
    """Arcs of truth joined at burn epochs (a `sim.truth.kinematics.Trajectory`); at a burn epoch the
    post-burn arc answers. TDB - tau runs on across the joins."""

    def __init__(self, base):
        self.t_start_s = float(base.t_start_s)
        self.t_end_s = float(base.t_end_s)
        self._starts = [self.t_start_s]
        self._arcs = [base]
        self._offsets = [0.0]            # TDB - tau of the whole path at each arc's start

    def add_arc(self, t_s: float, arc) -> None:
        """From t_s on, the trajectory is `arc` (its own TDB - tau zero at t_s)."""
        offset = float(self.tdb_minus_tau_s(np.array([t_s]))[0])
        keep = int(np.searchsorted(self._starts, t_s, side="left"))
        del self._starts[keep:], self._arcs[keep:], self._offsets[keep:]
        self._starts.append(float(t_s))
        self._arcs.append(arc)
        self._offsets.append(offset - float(arc.tdb_minus_tau_s(np.array([t_s]))[0]))

    def _split(self, t_s):
        t = np.asarray(t_s, dtype=np.float64)
        flat = t.reshape(-1)
        k = np.searchsorted(self._starts, flat, side="right") - 1
        return t.shape, flat, np.clip(k, 0, len(self._arcs) - 1)

    def state(self, t_s):
        shape, flat, k = self._split(t_s)
        r = np.empty((flat.size, 3))
        v = np.empty((flat.size, 3))
        for j in np.unique(k):
            sel = k == j
            r[sel], v[sel] = self._arcs[j].state(flat[sel])
        return r.reshape(shape + (3,)), v.reshape(shape + (3,))

    def position(self, t_s):
        return self.state(t_s)[0]

    def tdb_minus_tau_s(self, t_s):
        shape, flat, k = self._split(t_s)
        out = np.empty(flat.size)
        for j in np.unique(k):
            sel = k == j
            out[sel] = self._arcs[j].tdb_minus_tau_s(flat[sel]) + self._offsets[j]
        return out.reshape(shape)


def execute_burn(world, t_s: float, dv_commanded, model: ExecutionErrorModel, rng) -> np.ndarray:
    """The truth flies the burn: executed dv drawn, truth re-propagated from t_s; returns it."""
    if not isinstance(world.trajectory, SplicedTrajectory):
        world.trajectory = SplicedTrajectory(world.trajectory)
    traj = world.trajectory
    dv_x = draw_executed_dv(np.asarray(dv_commanded, float), model, rng)
    r, v = traj.state(np.array([t_s]))
    later = tuple(m for m in world.force.manoeuvres if m.t_s > t_s)
    force = dataclasses.replace(world.force, manoeuvres=later)
    arc = propagate_truth(r[0], v[0] + dv_x, t_s, traj.t_end_s, force,
                          ephemeris=getattr(world, "truth_positions", None), gm_path=world.gm_path)
    traj.add_arc(t_s, arc)
    world.burns.append((float(t_s), np.asarray(dv_commanded, float).copy(), dv_x))
    return dv_x


class BurnHost:
    """A cycle host around another: after each cycle, the truth executes the navigator's burns."""

    def __init__(self, inner, nav, world, truth: TruthSpec, photons=None):
        self.inner = inner
        self.nav = nav
        self.world = world
        self.photons = photons
        self.model = truth.burn_execution
        self.rng = stream(truth.seed, "manoeuvre_execution")

    def begin_cycle(self, k, target, t_start, t_end) -> None:
        self.inner.begin_cycle(k, target, t_start, t_end)

    def end_cycle(self, k, record) -> None:
        self.inner.end_cycle(k, record)
        burns = self.nav.burns.take_commanded()
        for t_s, dv in burns:
            execute_burn(self.world, t_s, dv, self.model, self.rng)
        if burns and self.photons is not None:
            self.photons.target = None       # regenerate the next dwell on the new arc
