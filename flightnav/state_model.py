"""The navigator's state model: propagation of the filter state and the onboard clock.

Filter state: [r (3), v (3), c b, c d, (srp_scale)] then the constant pulsar-direction angles,
then, for an uploaded oscillator class with aging, the clock aging c a (`flightnav.clock_model`).
`StateModel.step(x, t_s, dt_s)` returns ``(status, x_new, Phi, tdb_minus_tau_increment_s)``:
the craft part through the fixed-step propagator (with its STM), the clock as a random walk in
bias driven by the drift, the constant states held, and the TDB - tau increment over the step
(the proper-time integral of the propagated trajectory), so that the executive adds it to its
running integral without any side channel. `process_noise(dt_s)` is Q of the same states
(SNC acceleration noise, the two-state clock model; the SRP scale as a random walk).

Every array returned is owned by the model and overwritten at the next call (the EKF copies).

Propagation per segment (`dynamics.propagate_per_dwell`, default on): the craft part of the state
is propagated once per dwell-and-slew interval of the schedule (`flightnav.grid_segment`) and
each cycle's state, STM and TDB - tau increment are read off that segment; the process noise is
still per cycle (`process_noise(dt_s)`). Whoever changes the filter state other than through
`step` (a measurement update, a manoeuvre, a restore) calls `invalidate()`: the next step then
propagates a new segment from the new state (a state handed in that differs from the segment's
is also caught, counted in `segment.n_stale`, and re-propagated). Off: one propagator call per
step, as before.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import C_MPS
from flightnav import interfaces as itf
from flightnav.dynamics import Dynamics
from flightnav.grid_segment import GridSegment
from flightnav.clock_model import clock_model
from flightnav.process_noise import clock_q, clock_q3, snc_q
from flightnav.propagator import FixedStepPropagator
from flightnav.status import PropagationStatus


class StateModel:
    """Propagation and process noise of the navigator's filter state.

    Parameters
    ----------
    config : NavigatorConfig
    ephemeris
        Onboard ephemeris (gravity, SRP geometry).
    n_filter : int
        Filter-state dimension (navigation states plus direction-error states).
    """

    def __init__(self, config, ephemeris, n_filter: int):
        d = config.dynamics
        self.estimate_srp = bool(config.filter.estimate_srp_scale)
        self.n_state = 9 if self.estimate_srp else 8
        self.n_filter = int(n_filter)
        self.noise = config.noise
        self.clock = clock_model(config.noise)
        # the aging state, when the oscillator class has one, is the last filter state
        self.idx_aging = self.n_filter - 1 if self.clock.has_aging else None
        # the SRP scale multiplies the a priori Cr; when it is not estimated it is folded in here
        srp_fixed = float(d.srp_scale_apriori)
        cr = d.cr_apriori if self.estimate_srp else d.cr_apriori * srp_fixed
        dyn = Dynamics(ephemeris, area_to_mass_m2kg=d.area_to_mass_m2_kg, cr=cr, srp=True,
                       relativity=d.relativity)
        self.propagator = FixedStepPropagator(dyn, step_s=d.step_s,
                                              estimate_srp_scale=self.estimate_srp)
        self.segment = None
        if d.propagate_per_dwell and self.propagator.method == "picard":

            sch = config.schedule
            n_seg = sch.dwell_cycles(config.cycle_s) + sch.slew_cycles(config.cycle_s)
            self.segment = GridSegment(self.propagator, config.cycle_s, n_seg)
        n = self.n_filter
        self._x_dyn = np.zeros(self.propagator.n)
        self._x_new = np.zeros(n)
        self._phi = np.eye(n)
        self._phi.flags.writeable = False   # handed out: a caller cannot alter the kept entries
        self._phi_dt_s = None               # the dt_s of Phi's constant part (see step)
        self._q = np.zeros((n, n))
        self._q6 = np.zeros((6, 6))
        self._q2 = np.zeros((2, 2))
        self._q3 = np.zeros((3, 3))
        self._q.flags.writeable = False     # handed out: a caller cannot alter the cached Q
        self._q_key = None                  # the inputs `_q` was computed from (see process_noise)
        self.n_q_computed = 0               # times Q was computed (not served from the cache)

    def invalidate(self) -> None:
        """The filter state changed outside `step`: the next step propagates afresh."""
        if self.segment is not None:
            self.segment.invalidate()

    def _propagate(self, x_dyn, t_s, dt_s):
        if self.segment is not None:
            out = self.segment.next(x_dyn, t_s, dt_s)
            if out is not None:
                return out
        prop = self.propagator
        return prop.propagate(x_dyn, t_s, dt_s, n_steps=prop.n_steps_for(dt_s))

    def step(self, x, t_s: float, dt_s: float):
        """Propagate the filter state from TDB `t_s` over `dt_s`.

        Returns (status, x_new, Phi, tdb_minus_tau_increment_s); on a nonzero status the state
        is not advanced (x, the last Phi and a zero increment are returned).
        """
        x_dyn, x_new, phi = self._x_dyn, self._x_new, self._phi
        n, ns = self.n_filter, self.n_state
        x_dyn[:6] = x[:6]
        if self.estimate_srp:
            x_dyn[6] = x[itf.IDX_SRP_SCALE]
        status, xd, phid, d_i = self._propagate(x_dyn, t_s, dt_s)
        if status != PropagationStatus.OK:
            return int(status), x, phi, 0.0
        x_new[:6] = xd[:6]
        x_new[6] = x[6] + x[7] * dt_s
        x_new[7] = x[7]
        if n > ns:
            x_new[ns:] = x[ns:]
        if self.estimate_srp:
            x_new[8] = xd[6]
        ia = self.idx_aging
        if ia is not None:              # c a drives the drift, and the bias through it
            x_new[6] += 0.5 * x[ia] * dt_s * dt_s
            x_new[7] += x[ia] * dt_s
        phi.flags.writeable = True
        if dt_s != self._phi_dt_s:
            self._phi_constant_part(dt_s)
        phi[:6, :6] = phid[:6, :6]
        if self.estimate_srp:
            phi[:6, 8] = phid[:6, 6]
        phi.flags.writeable = False
        return 0, x_new, phi, float(d_i)

    def _phi_constant_part(self, dt_s: float) -> None:
        """The entries of Phi that depend on `dt_s` only (clock, direction states, aging);
        kept between steps of the same `dt_s` (the constant cycle): `step` then writes the
        dynamics' blocks alone."""
        phi, ns = self._phi, self.n_state
        self._phi_dt_s = None
        phi[:] = 0.0
        phi[6, 6] = phi[7, 7] = 1.0
        phi[6, 7] = dt_s
        if self.n_filter > ns:
            np.fill_diagonal(phi[ns:, ns:], 1.0)
        if self.estimate_srp:
            phi[8, 8] = 1.0
        ia = self.idx_aging
        if ia is not None:
            phi[6, ia] = 0.5 * dt_s * dt_s
            phi[7, ia] = dt_s
        self._phi_dt_s = dt_s

    def process_noise(self, dt_s: float):
        """Q over `dt_s` for the filter state (the direction-error states have none).

        The returned array is the model's own, read-only. Q depends only on `dt_s` and the noise
        coefficients: for the same inputs as the last call (the constant cycle step) the Q
        computed then is returned as it is, i.e. the same bits; any other input recomputes it."""
        q = self.noise
        key = (float(dt_s), q.accel_psd_m2_s3, q.clock_h0_s, q.clock_h_minus2_hz, q.srp_scale_psd_1_s,
               self.estimate_srp, q.oscillator)
        if key == self._q_key:
            return self._q
        self._q_key = None
        self._q.flags.writeable = True
        try:
            out = self._compute_q(q, dt_s)
        finally:
            self._q.flags.writeable = False
        self._q_key = key
        self.n_q_computed += 1
        return out

    def _compute_q(self, q, dt_s: float):
        out = self._q
        out[:] = 0.0
        snc_q(q.accel_psd_m2_s3, dt_s, out=self._q6)
        out[:6, :6] = self._q6
        ck, ia = self.clock, self.idx_aging
        if ia is None:
            clock_q(ck.h0_s, ck.h_minus2_hz, dt_s, out=self._q2)
            out[6:8, 6:8] = self._q2 * (C_MPS * C_MPS)      # (s, s/s) -> (m, m/s)
        else:
            clock_q3(ck.h0_s, ck.h_minus2_hz, ck.aging_q3_1_s3, dt_s, out=self._q3)
            idx = (6, 7, ia)
            for i in range(3):
                for j in range(3):
                    out[idx[i], idx[j]] = self._q3[i, j] * (C_MPS * C_MPS)
        if self.estimate_srp:
            out[8, 8] = q.srp_scale_psd_1_s * abs(dt_s)
        return out


class InjectedStateModel:
    """A state model from injected callables (tests): ``propagate(x, t_s, dt_s)`` returning
    (status, x_new, Phi) or (status, x_new, Phi, tdb_minus_tau_increment_s), and
    ``process_noise(dt_s) -> Q``. Without an increment, TDB - tau is held at 0."""

    propagator = None

    def __init__(self, propagate, process_noise):
        self._propagate = propagate
        self.process_noise = process_noise

    def invalidate(self) -> None:
        """Nothing is kept between steps."""

    def step(self, x, t_s: float, dt_s: float):
        out = self._propagate(x, t_s, dt_s)
        if len(out) == 4:
            return out
        status, x_new, phi = out
        return status, x_new, phi, 0.0
