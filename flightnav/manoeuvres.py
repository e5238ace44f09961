"""Manoeuvres in the flight software: commanded burns and onboard-computed TCMs (no I/O).

Both kinds are impulsive and happen at a cycle boundary G_k (the end of the cycle whose end is
at or after the requested epoch), between cycles: the state has been propagated to G_k and the
burn then changes it,

    x[3:6] += dv,    P[3:6, 3:6] += execution_covariance(dv)  (flightnav.guidance),

so the filter's next propagation carries the execution uncertainty. A dwell running at the burn
is abandoned (its trajectory and mid-dwell snapshot would straddle the velocity step).

* Commanded (telecommand CommandKind.MANOEUVRE: dv_mps, epoch_s): queued in a fixed table.
* Onboard TCM (GuidanceConfig.tcm_epochs_s): at its epoch `flightnav.guidance.BPlaneTargeter`
  solves, from the navigation estimate, the dv that puts the predicted Mars B-plane (at
  GuidanceConfig.t_bplane_s) on the aim point. Bounded iterations; on failure the status is
  logged and counted (`n_tcm_failed`, record flag TCM_FAILED) and nothing is commanded.

Every executed burn is logged (`log`: epoch, commanded dv, source, status, post-burn state and
covariance) and queued for the host's thrusters (`take_commanded`): the truth executes them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flightnav.dynamics import Dynamics
from flightnav.guidance import (BPlaneTargeter, TargetingConfig, TargetingStatus,
                                execution_covariance)
from flightnav.propagator import FixedStepPropagator
from flightnav.status import RecordFlag, UplinkCode

BURN_TABLE_CAPACITY = 16
SOURCE_COMMAND = "command"
SOURCE_TCM = "tcm"


class BurnLogEntry(NamedTuple):
    epoch_s: float               # TDB of the burn (a cycle boundary)
    dv_mps: np.ndarray           # commanded dv (zeros when targeting failed)
    source: str                  # SOURCE_COMMAND or SOURCE_TCM
    status: int                  # TargetingStatus (OK for commands)
    iterations: int
    x_after: np.ndarray          # filter state right after the burn (n_filter)
    P_after: np.ndarray          # filter covariance right after the burn


class Manoeuvres:
    """Burn table, TCM epochs and the targeter of one navigator."""

    def __init__(self, config, ephemeris, estimate_srp: bool, grid_epoch_s):
        g = config.guidance
        self.g = g
        self.estimate_srp = bool(estimate_srp)
        self._grid = grid_epoch_s
        self._pending = []               # (epoch_s, dv) commanded, at most BURN_TABLE_CAPACITY
        self._tcm = sorted(float(t) for t in g.tcm_epochs_s)
        self._next_tcm = 0
        self._out = []                   # (epoch_s, dv) for the thrusters, since take_commanded
        self.log = []
        self.n_tcm_ok = 0
        self.n_tcm_failed = 0
        self.targeter = self._build_targeter(config, ephemeris) if self._tcm else None

    def _build_targeter(self, config, ephemeris):
        d = config.dynamics
        cr = d.cr_apriori if self.estimate_srp else d.cr_apriori * d.srp_scale_apriori
        dyn = Dynamics(ephemeris, area_to_mass_m2kg=d.area_to_mass_m2_kg, cr=cr, srp=True,
                       relativity=d.relativity)
        prop = FixedStepPropagator(dyn, step_s=self.g.step_s,
                                   estimate_srp_scale=self.estimate_srp)
        tc = TargetingConfig(max_iter=self.g.max_iter, tol_b_m=self.g.tol_b_m,
                             dv_max_mps=self.g.dv_max_mps, target_time=self.g.target_time)
        return BPlaneTargeter(prop, tc)

    # ---- uplink -------------------------------------------------------------------------------
    def command(self, cmd, now_s: float) -> int:
        """Queue a commanded burn (UPLINK_* code)."""
        dv = np.asarray(cmd.dv_mps, dtype=float).reshape(-1)
        epoch = float(cmd.epoch_s)
        if (dv.shape != (3,) or not np.all(np.isfinite(dv)) or not math.isfinite(epoch)
                or epoch < now_s or len(self._pending) >= BURN_TABLE_CAPACITY):
            return UplinkCode.BAD_MANOEUVRE
        self._pending.append((epoch, dv.copy()))
        self._pending.sort(key=lambda p: p[0])
        return UplinkCode.OK

    # ---- per cycle ----------------------------------------------------------------------------
    def due(self, t_s: float) -> bool:
        """A burn or TCM is due at the cycle boundary t_s."""
        return bool((self._pending and self._pending[0][0] <= t_s)
                    or (self._next_tcm < len(self._tcm) and self._tcm[self._next_tcm] <= t_s))

    def execute_due(self, ekf, t_s: float) -> int:
        """Apply every burn due at t_s to the filter (state and covariance); RecordFlag bits."""
        flags = 0
        while self._pending and self._pending[0][0] <= t_s:
            _, dv = self._pending.pop(0)
            flags |= self._apply(ekf, t_s, dv, SOURCE_COMMAND, TargetingStatus.OK, 0)
        while self._next_tcm < len(self._tcm) and self._tcm[self._next_tcm] <= t_s:
            self._next_tcm += 1
            res = self._target(ekf.x, t_s)
            if res.status != TargetingStatus.OK:
                self.n_tcm_failed += 1
                self._log(ekf, t_s, np.zeros(3), SOURCE_TCM, res.status, res.iterations)
                flags |= RecordFlag.TCM_FAILED
                continue
            self.n_tcm_ok += 1
            flags |= self._apply(ekf, t_s, res.dv_mps, SOURCE_TCM, res.status, res.iterations)
        return flags

    def _target(self, x, t_s):
        g = self.g
        xd = np.zeros(self.targeter.prop.n)
        xd[0:6] = x[0:6]
        if self.estimate_srp:
            xd[6] = x[8]
        return self.targeter.solve(xd, t_s, g.t_bplane_s, g.aim_b_t_m, g.aim_b_r_m,
                                   g.aim_t_closest_s if g.target_time else math.nan)

    def _apply(self, ekf, t_s, dv, source, status, iterations) -> int:
        g = self.g
        ekf.x[3:6] += dv
        ekf.P[3:6, 3:6] += execution_covariance(dv, g.sigma_mag_frac, g.sigma_point_rad,
                                                g.sigma_fixed_mps)
        self._out.append((t_s, np.array(dv, dtype=float)))
        self._log(ekf, t_s, dv, source, status, iterations)
        return RecordFlag.MANOEUVRE

    def _log(self, ekf, t_s, dv, source, status, iterations):
        self.log.append(BurnLogEntry(float(t_s), np.array(dv, dtype=float), source, int(status),
                                     int(iterations), ekf.x.copy(), ekf.P.copy()))

    def take_commanded(self) -> list:
        """(epoch_s, dv) of the burns executed since the last call (the thrusters' commands)."""
        out, self._out = self._out, []
        return out
