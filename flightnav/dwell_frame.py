"""One dwell's frame: its event buffer, its estimated trajectory and mid-dwell snapshot, and the
framing of its events on the estimated clock and the estimated pulsar direction.

Everything is allocated once at construction (the buffers, the trajectory, the snapshot, the
STM accumulator and the position callback handed to the TOA chain) and reused by every dwell.

* Events: pulled from the driver into the dwell buffer while a dwell runs, otherwise drained
  into a scratch buffer and counted (`n_unexpected_events`). Beyond the buffer's capacity they
  are counted as overflow and dropped: the dwell keeps the earliest events that fit (it is
  effectively shortened and its sigma grows accordingly).
* Trajectory: the propagated state at each cycle boundary; at the grid epoch nearest the dwell
  midpoint (G_mid) the state and covariance are snapshot, and the STM from G_mid on is
  accumulated (the EKF's delayed update). A propagation fault breaks the trajectory and the
  dwell is refused.
* Framing: the clock window from the estimated clock at the dwell's start (widened to the
  events: an edge photon may fall microseconds outside), the TOA reference epoch, the
  trajectory's times relative to it and the TDB - tau polynomial.
"""

from __future__ import annotations

import numpy as np

from flightnav import barycentre as bc
from flightnav import clock as clk
from flightnav import interfaces as itf
from flightnav.cycle_grid import CycleGrid
from flightnav.phase_prediction import DwellContext
from flightnav.status import EventFlag, RecordFlag

SCRATCH_EVENTS = 8192
MAX_READS_PER_CYCLE = 4096      # bound on read_events calls per cycle (33M events)


class DwellFrame:
    """Buffers and framing of the current dwell.

    Parameters
    ----------
    capacity : int
        Dwell-buffer capacity (events).
    n_dwell : int
        Cycles per dwell.
    n_filter : int
        Filter-state dimension (snapshot sizes).
    grid : CycleGrid
    ephemeris
        Onboard ephemeris (the Sun's position for the TOA chain's delay).
    """

    def __init__(self, capacity: int, n_dwell: int, n_filter: int, grid: CycleGrid, ephemeris):
        n = int(n_filter)
        self.n_dwell = int(n_dwell)
        self.grid = grid
        self._ephemeris = ephemeris
        self.events = np.zeros(int(capacity), dtype=itf.EVENT_DTYPE)
        self.clock = np.zeros(int(capacity), dtype=np.int64)
        self._scratch = np.zeros(SCRATCH_EVENTS, dtype=itf.EVENT_DTYPE)
        self.traj = itf.DwellTrajectory(self.n_dwell + 2)
        self.x_start = np.zeros(n)
        self.x_mid = np.zeros(n)
        self.P_mid = np.zeros((n, n))
        self.phi_acc = np.eye(n)
        self._tmp = np.zeros((n, n))
        self._t_ref_s = 0.0
        self.start_k = 0
        self.n_events = 0
        self.overflow = 0
        self.have_mid = False
        self.broken = False
        self.tdb_minus_tau_start_s = 0.0
        self.n_unexpected_events = 0
        self.n_bad_events = 0

    # ---- events
    def read_events(self, source, observing: bool) -> int:
        """Pull this cycle's events; returns FLAG_* bits."""
        flags = 0
        cap = self.events.shape[0]
        for _ in range(MAX_READS_PER_CYCLE):
            if observing and self.n_events < cap:
                space = cap - self.n_events
                got = int(source.read_events(self.events[self.n_events:]))
                got = min(max(got, 0), space)
                self.n_events += got
                if got < space:
                    break
            else:
                got = int(source.read_events(self._scratch))
                got = min(max(got, 0), SCRATCH_EVENTS)
                if observing:
                    self.overflow += got
                    if got:
                        flags |= RecordFlag.DWELL_OVERFLOW
                else:
                    self.n_unexpected_events += got
                if got < SCRATCH_EVENTS:
                    break
        return flags

    def usable_clock(self) -> int:
        """Good events' clock readings into `clock`, time ordered; returns their number."""
        n = self.n_events
        ev = self.events[:n]
        good = (ev["flags"] & np.uint8(EventFlag.BAD)) == 0     # a uint8 mask keeps uint8 work
        m = int(np.count_nonzero(good))
        if m < n:
            self.n_bad_events += n - m
            self.clock[:m] = ev["clock_ns"][good]
        else:
            self.clock[:m] = ev["clock_ns"]
        # a driver may deliver a few events out of order: the TOA chain needs time order
        self.clock[:m].sort(kind="stable")
        return m

    # ---- trajectory
    def start(self, k: int, in_step: bool, x, tdb_minus_tau_s: float) -> None:
        """Open the dwell at cycle k with the filter state x (in_step: the filter epoch is G_k)."""
        self.start_k = k
        self.n_events = 0
        self.overflow = 0
        self.have_mid = False
        self.broken = not in_step
        self.traj.reset(self.grid.epoch(k))
        np.copyto(self.x_start, x)
        self.tdb_minus_tau_start_s = tdb_minus_tau_s
        self._append(0.0, x, tdb_minus_tau_s)

    def _append(self, t_rel_s, x, tdb_minus_tau_s):
        if not self.traj.append(t_rel_s, x[0:3], x[3:6], tdb_minus_tau_s):
            self.broken = True

    def track(self, k: int, in_step: bool, ekf, tdb_minus_tau_s: float) -> None:
        """After cycle k's prediction (in_step: the filter reached G_k+1): sample, snapshot at
        mid-dwell, accumulate the STM after it."""
        if not in_step:
            self.broken = True
            return
        self._append((k + 1 - self.start_k) * self.grid.cycle_s, ekf.x, tdb_minus_tau_s)
        if k + 1 == self.mid_k:
            np.copyto(self.x_mid, ekf.x)
            np.copyto(self.P_mid, ekf.P)
            self.phi_acc.fill(0.0)
            np.fill_diagonal(self.phi_acc, 1.0)
            self.have_mid = True
        elif self.have_mid:
            np.matmul(ekf.F, self.phi_acc, out=self._tmp)
            np.copyto(self.phi_acc, self._tmp)

    @property
    def mid_k(self) -> int:
        return self.start_k + self.n_dwell // 2

    def complete(self) -> bool:
        """The trajectory has every sample of the dwell and the mid snapshot."""
        return not self.broken and self.have_mid and self.traj.n == self.n_dwell + 1

    # ---- framing
    def context(self, m: int, n_dir, distance_m: float, timing_model) -> DwellContext:
        """The TOA chain's context of the dwell's m usable events, framed on the estimated
        clock at the dwell's start and along the estimated direction `n_dir`."""
        grid, traj, xs = self.grid, self.traj, self.x_start
        i_start = self.tdb_minus_tau_start_s
        b0 = clk.bias_s(xs)
        d0 = clk.drift(xs)
        g_start = grid.epoch(self.start_k)
        g_end = grid.epoch(self.start_k + self.n_dwell)
        i_end = float(traj.tdb_minus_tau_s[traj.n - 1])
        start_nom = clk.nominal_reading_ns(g_start, grid.t0, b0, i_start)
        end_nom = clk.nominal_reading_ns(g_end, grid.t0,
                                         clk.bias_at_s(xs, self.n_dwell * grid.cycle_s), i_end)
        start_ns = min(start_nom, int(self.clock[0]))
        end_ns = max(end_nom, int(self.clock[m - 1]))
        t_ref = bc.reference_epoch(grid.t0, start_ns, b0, i_start)
        # trajectory sample times relative to the TOA reference epoch
        off = float(g_start - t_ref)
        traj.ref_epoch = t_ref
        traj.t_s[: traj.n] = off + np.arange(traj.n) * grid.cycle_s
        poly = clk.tdb_minus_tau_poly(traj.t_s, traj.tdb_minus_tau_s, traj.n)
        self._t_ref_s = float(t_ref.to_seconds())
        return DwellContext(grid.t0, start_ns, end_ns, b0, d0, i_start, poly, self._positions,
                            n_dir, distance_m, timing_model)

    def _positions(self, offsets_s):
        """Estimated craft and Sun positions at craft-TDB offsets from the reference epoch."""
        o = np.asarray(offsets_s, dtype=np.float64)
        return self.traj.position_at(o), self._ephemeris.position("sun", self._t_ref_s + o)
