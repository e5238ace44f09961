"""The navigator executive: the fixed-step cycle over its parts.

One call of `Navigator.step(source)` runs one cycle k over [G_k, G_k+1], G_k = t0 + k cycle_s
(nominal TDB grid; the cycle protocol is in `flightnav.interfaces`):

1. due timing-model uploads become current (`flightnav.timing_manager`);
2. events are pulled from the event source into the dwell buffer while a dwell is running,
   otherwise drained and counted (`flightnav.dwell_frame`);
3. the state model (`flightnav.state_model`) propagates the filter state to G_k+1 and returns
   the TDB - tau increment, added to the onboard proper-time integral; the EKF
   (`flightnav.ekf`) takes the propagation (F = STM, Q from the process-noise model);
4. during a dwell the propagated state is sampled into the dwell's trajectory, with the
   mid-dwell snapshot and the STM from it (`flightnav.dwell_frame`);
5. at dwell end: timing-model check, event count, cycle-ambiguity guard, TOA estimation framed
   along the estimated pulsar direction (`flightnav.direction_states`), the gated EKF update;
6. the schedule moves on (`flightnav.scheduler`) and one navigation-solution record is returned
   (a copy of a preallocated 0-d record).

The decisions behind each step (measurement epoch, overflow, schedule, faults, strict mode,
reset and restore, direction states) are in docs/design.md, "The navigator executive".

Manoeuvres (`flightnav.manoeuvres`): burns and TCMs between cycles, then `_state_changed()`.
Cycle length: default 2500 s (a 5e4 s dwell is 20 cycles, a 600 s slew rounds up to one). The
state model propagates once per dwell-and-slew interval and reads each cycle off that segment
(`flightnav.grid_segment`; `dynamics.propagate_per_dwell`); a change of the state outside the
time update (an accepted measurement update, a burn, a restore) calls `_state_changed()`.
Memory: the parts' buffers are allocated at construction; the TOA chain allocates its own
per-dwell set-up (a few small arrays) once per dwell.
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.pulsars import timing_model_error_s
from ephemeris.timescales import MissionTime
from flightnav import ekf as E
from flightnav import interfaces as itf
from flightnav import measurement as meas
from flightnav.clock import ProperTimeIntegral
from flightnav.config import ConfigError, NavigatorConfig
from flightnav.clock_model import clock_model
from flightnav.direction_states import DirectionStates
from flightnav.cycle_grid import CycleGrid
from flightnav.dwell_frame import DwellFrame
from flightnav.manoeuvres import Manoeuvres
from flightnav.reset_restore import ResetRestoreMixin
from flightnav.scheduler import MODE_IDLE, MODE_SLEW, Scheduler
from flightnav.state_model import InjectedStateModel, StateModel
from flightnav.status import (CommandKind, EkfStatus, Health, MeasCode, RecordFlag, ToaStatus,
                              UplinkCode)
from flightnav.telemetry import copy_record, fill_record
from flightnav.timing_manager import TimingModelManager
from flightnav.toa import PulseTemplate, ToaEstimator, ToaResult

# Strict mode default of new navigators: re-raise what the last-line-of-defence handler of `step`
# would count. Off in flight; the test suite turns it on (tests/conftest.py).
STRICT_DEFAULT = False

# the bits every cycle sets, as plain ints: an int or'd with an IntFlag member goes through
# enum's operator and builds a flag object (the same value)
_OBSERVING, _SLEWING, _IDLE = (int(f) for f in (RecordFlag.OBSERVING, RecordFlag.SLEWING,
                                                  RecordFlag.IDLE))


class Navigator(ResetRestoreMixin):
    """The flight navigation executive.

    Parameters
    ----------
    config : NavigatorConfig
        Checked here (`ConfigError` on a bad value; the only exception the navigator raises
        outside strict mode).
    pulsars : sequence
        One object per name in `config.schedule.pulsars`, in that order, with the attributes of
        `ephemeris.pulsars.Pulsar` used here: `name, kind, unit_vector_icrf, distance_m,
        period_s`, optionally `pos_err_mas`, and `profile` when `toa_estimators` is not given.
    ephemeris
        Onboard ephemeris (`ephemeris.onboard.OnboardEphemeris`).
    x0 : ndarray (9,)
        Initial state estimate at t0 ([r, v, c b, c d, srp_scale]).
    P0 : ndarray (9, 9) or (n_state, n_state)
        Initial covariance (the srp_scale row/column is ignored unless it is estimated).
    toa_estimators : sequence, optional
        One `flightnav.toa.ToaEstimator`-like object per pulsar (default: built with the
        dwell-buffer capacity from `templates`, else from the pulsars' profiles).
    templates : mapping, optional
        pulsar name -> samples of its TOA template f at phases k/n (the load document's).
    propagate, process_noise : callable, optional
        Replace the full-state propagator ``propagate(x, t_s, dt_s) -> (status, x_new, Phi)``
        (or with a fourth element, the TDB - tau increment; without it TDB - tau is held at 0)
        and ``process_noise(dt_s) -> Q`` (tests).
    model_error_s : callable, optional
        ``model_error_s(pulsar_index, age_s) -> s`` (default: ephemeris.pulsars.timing_model_error_s).
    strict : bool, optional
        Re-raise unexpected exceptions instead of counting them (default `STRICT_DEFAULT`).
    """

    def __init__(self, config: NavigatorConfig, pulsars, ephemeris, x0, P0, toa_estimators=None,
                 propagate=None, process_noise=None, model_error_s=None, strict=None,
                 templates=None):
        config.check()
        self.config = config
        self.strict = STRICT_DEFAULT if strict is None else bool(strict)
        sched = config.schedule
        self.pulsars = tuple(pulsars)
        self.pulsar_names = tuple(p.name for p in self.pulsars)
        if self.pulsar_names != tuple(sched.pulsars):
            raise ConfigError(f"navigator: pulsars {self.pulsar_names} do not match "
                              f"schedule.pulsars {tuple(sched.pulsars)}")
        self.ephemeris = ephemeris
        self.t0 = config.t0
        self.grid = CycleGrid(config.t0, config.cycle_s)
        self.cycle_s = self.grid.cycle_s
        self.estimate_srp = bool(config.filter.estimate_srp_scale)
        self.n_state = 9 if self.estimate_srp else 8
        self.srp_scale_fixed = float(config.dynamics.srp_scale_apriori)
        self._period_s = np.array([float(p.period_s) for p in self.pulsars])
        self._distance_m = np.array([float(p.distance_m) for p in self.pulsars])
        self.directions = DirectionStates(self.pulsars, self.n_state,
                                          config.filter.direction_error_states,
                                          config.filter.proper_motion)
        # an oscillator class with aging adds one clock state after the direction states
        self.clock_model = clock_model(config.noise)
        self.n_filter = n = self.directions.n_filter + (1 if self.clock_model.has_aging else 0)
        self.model = self._build_state_model(propagate, process_noise)
        # bound methods, not closures: a deepcopy or pickle of the navigator then carries its
        # own propagator (a closure would be shared by a deepcopy and cannot be pickled)
        self.ekf = E.NavEKF(n, self._ekf_propagate, self.model.process_noise,
                            config.filter.gate_probability,
                            config.filter.reject_log_capacity)
        self.log = self.ekf.log
        self._initialise_filter(x0, P0)
        self.timing = self._build_timing(model_error_s)
        self.toa = tuple(toa_estimators if toa_estimators is not None
                         else self._build_toa_estimators(templates or {}))
        self._toa_result = ToaResult()
        self.last_toa_reason = ""
        self.schedule = Scheduler(sched, self.cycle_s, self.directions.n_hat, ephemeris)
        self.burns = Manoeuvres(config, ephemeris, self.estimate_srp, self._grid_s)
        self.schedule.attach_information(self)
        self.n_dwell = self.schedule.n_dwell
        self.frame = DwellFrame(sched.dwell_buffer_events, self.n_dwell, n, self.grid, ephemeris)
        self._H = np.zeros(n)
        self._guard = np.zeros(n)
        self._rec = itf.empty_nav_solution()
        self.k = 0                      # next cycle to run
        self.k_state = 0                # grid index of the filter epoch
        self.tdb_minus_tau = ProperTimeIntegral()
        self.last_dwell_events = 0
        self.n_accepted = 0
        self.n_rejected = 0
        self.n_dwells = 0
        self.n_internal_faults = 0      # exceptions counted by the handler of `step`
        self.fault_counts = {}          # exception type name -> count
        self.last_fault = ""            # "Type: message" of the last one
        self._t_last_accept_s = self.grid.t0_s
        self._cov_fault = False
        self._cycle_status = 0          # this cycle's FLAG_* bits so far (for the fault handler)
        self._cycle_meas = MeasCode.NONE
        self._init_reset_state()
        self.schedule.begin_next(0, self._grid_s(0), self.ekf.x[0:3])

    # ---- construction helpers ----------------------------------------------------------------
    def _build_state_model(self, propagate, process_noise):
        if propagate is None and process_noise is None:
            return StateModel(self.config, self.ephemeris, self.n_filter)
        built = None
        if propagate is None or process_noise is None:
            built = StateModel(self.config, self.ephemeris, self.n_filter)
        return InjectedStateModel(propagate if propagate is not None else built.step,
                                  process_noise if process_noise is not None
                                  else built.process_noise)

    def _initialise_filter(self, x0, P0):
        n, ns = self.n_filter, self.n_state
        x0 = np.asarray(x0, dtype=np.float64).reshape(-1)
        P0 = np.asarray(P0, dtype=np.float64)
        if x0.shape != (itf.NAV_STATE_DIM,):
            raise ConfigError(f"navigator: x0 must have {itf.NAV_STATE_DIM} elements, got {x0.shape}")
        if P0.shape[0] < ns or P0.shape != (P0.shape[0], P0.shape[0]):
            raise ConfigError(f"navigator: P0 must be square with at least {ns} rows, got {P0.shape}")
        xf = np.zeros(n)
        xf[:ns] = x0[:ns]
        Pf = np.zeros((n, n))
        Pf[:ns, :ns] = P0[:ns, :ns]
        self.directions.set_prior(Pf)
        if self.clock_model.has_aging:
            Pf[n - 1, n - 1] = self.clock_model.aging_sigma_mps2 ** 2
        if self.ekf.initialise(xf, Pf) != EkfStatus.OK:
            raise ConfigError("navigator: P0 is not symmetric positive definite (or x0/P0 not finite)")

    def _build_timing(self, model_error_s):
        if model_error_s is None:
            model_error_s = self._catalogue_model_error_s
        return TimingModelManager(self.pulsar_names, [p.kind for p in self.pulsars],
                                  self.config.timing, model_error_s)

    def _ekf_propagate(self, x, t_s, dt_s):
        return self.model.step(x, t_s, dt_s)[:3]

    def _catalogue_model_error_s(self, i, age_s):
        return timing_model_error_s(self.pulsars[i], age_s)

    def _build_toa_estimators(self, templates):
        cap = int(self.config.schedule.dwell_buffer_events)
        # from_profile places the profile's bin means at bin centres (no half-bin TOA shift);
        # uploaded samples are point values at k/n
        f = self.config.filter
        return [ToaEstimator(PulseTemplate(templates[p.name]) if p.name in templates
                             else PulseTemplate.from_profile(p.profile, n=4096), max_events=cap,
                             track_n_sigma=f.tracking_window_n_sigma,
                             track_false_alarm=f.tracking_false_alarm,
                             track_max_prior_sigma_cycles=f.tracking_max_prior_sigma_cycles)
                for p in self.pulsars]

    # ---- views kept for callers (tests, tools) ------------------------------------------------
    @property
    def propagator(self):
        return self.model.propagator

    @property
    def n_sun_exclusions(self) -> int:
        return self.schedule.n_sun_exclusions

    @property
    def n_unexpected_events(self) -> int:
        return self.frame.n_unexpected_events

    @property
    def n_bad_events(self) -> int:
        return self.frame.n_bad_events

    # ---- the cycle protocol ------------------------------------------------------------------
    def grid_epoch(self, k: int) -> MissionTime:
        """Nominal TDB epoch G_k = t0 + k cycle_s (exact: whole ns from t0)."""
        return self.grid.epoch(k)

    def _grid_s(self, k: int) -> float:
        return self.grid.seconds(k)

    def cycle_window(self):
        """(t_start, t_end) of the next cycle to run."""
        return self.grid_epoch(self.k), self.grid_epoch(self.k + 1)

    @property
    def target(self):
        """Name of the pulsar observed during the next cycle, or None (slewing / idle)."""
        i = self.schedule.target_index
        return self.pulsar_names[i] if i >= 0 else None

    @property
    def target_index(self) -> int:
        return self.schedule.target_index

    def uplink(self, item) -> int:
        """Accept an uplinked item (TimingModelUpload, GlitchNotice, Command); UPLINK_* code."""
        if isinstance(item, itf.TimingModelUpload):
            return self.timing.submit(item)
        if isinstance(item, itf.GlitchNotice):
            return self.timing.glitch(item)
        if isinstance(item, itf.Command):
            return self._command(item)
        return UplinkCode.UNKNOWN_ITEM

    def _command(self, cmd: itf.Command) -> int:
        sch = self.schedule
        if cmd.kind == CommandKind.SUSPEND_OBSERVATIONS:
            sch.suspended = True
            sch.abort_dwell()
            return UplinkCode.OK
        if cmd.kind == CommandKind.RESUME_OBSERVATIONS:
            sch.suspended = False
            self._retry_schedule()
            return UplinkCode.OK
        if cmd.kind in (CommandKind.CLEAR_SUSPECT, CommandKind.SKIP_PULSAR, CommandKind.UNSKIP_PULSAR):
            i = self.timing.index.get(cmd.pulsar, -1)
            if i < 0:
                return UplinkCode.UNKNOWN_PULSAR
            if cmd.kind == CommandKind.CLEAR_SUSPECT:
                return self.timing.clear_suspect(cmd.pulsar)
            sch.skip[i] = cmd.kind == CommandKind.SKIP_PULSAR
            if sch.skip[i] and sch.target_index == i:
                sch.abort_dwell()
            self._retry_schedule()
            return UplinkCode.OK
        if cmd.kind == CommandKind.MANOEUVRE:
            return self.burns.command(cmd, self._grid_s(self.k))
        return UplinkCode.UNKNOWN_ITEM

    def _retry_schedule(self):
        if self.schedule.mode == MODE_IDLE:
            self.schedule.begin_next(self.k, self._grid_s(self.k), self.ekf.x[0:3])

    # ---- one cycle ---------------------------------------------------------------------------
    def step(self, source) -> np.ndarray:
        """Run cycle k: events, propagation, dwell processing; return its nav-solution record.

        The one last line of defence of the flight code: an unexpected exception is counted
        and reported in the record, and the executive goes on (strict mode: re-raised)."""
        k = self.k
        try:
            self._cycle(source)
        except Exception as exc:  # noqa: BLE001 (the executive's one broad handler, see notes)
            if self.strict:
                raise
            self._count_fault(k, exc)
        self._checkpoint_if_due()
        return copy_record(self._rec)

    def _count_fault(self, k, exc):
        name = type(exc).__name__
        self.n_internal_faults += 1
        self.fault_counts[name] = self.fault_counts.get(name, 0) + 1
        self.last_fault = f"{name}: {exc}"
        self._cov_fault = True           # health FAULT for this cycle's record
        status = self._cycle_status | RecordFlag.INTERNAL_FAULT
        self._fill_record(self._rec, k, status, self._cycle_meas, self.schedule.observing)
        if self.k == k:                  # the cycle did not finish: move on to the next
            self.k = k + 1
            self.schedule.advance(self.k, self._grid_s(self.k), self.ekf.x[0:3])

    def _cycle(self, source):
        k = self.k
        rec = self._rec
        self._cycle_status, self._pending_flags = self._pending_flags, 0
        self._cycle_meas = MeasCode.NONE
        self._cov_fault = False
        if self.timing.advance(self._grid_s(k)):
            self._cycle_status |= RecordFlag.UPLINK_APPLIED
        sch = self.schedule
        observing = sch.observing
        if observing and sch.dwell_cycle == 0:
            self.frame.start(k, self.k_state == k, self.ekf.x, self.tdb_minus_tau.value_s)
            self.n_dwells += 1
        self._cycle_status |= self.frame.read_events(source, observing)
        self._predict(k)
        if observing:
            self._cycle_status |= _OBSERVING
            self.frame.track(k, self.k_state == k + 1, self.ekf, self.tdb_minus_tau.value_s)
            sch.dwell_cycle += 1
            if sch.dwell_cycle >= self.n_dwell:
                self._end_dwell(rec)
        elif sch.mode == MODE_SLEW:
            self._cycle_status |= _SLEWING
        else:
            self._cycle_status |= _IDLE
        self._burn(k + 1)
        if self.timing.any_suspect():
            self._cycle_status |= RecordFlag.MODEL_SUSPECT
        if sch.sun_flag:
            self._cycle_status |= RecordFlag.SUN_EXCLUDED      # raised when the turn was passed
            sch.sun_flag = False
        self._fill_record(rec, k, self._cycle_status, self._cycle_meas, observing)
        self.k = k + 1
        sch.advance(self.k, self._grid_s(self.k), self.ekf.x[0:3])

    def _predict(self, k):
        """Time update to G_k+1 through the state model; the TDB - tau integral follows it."""
        dt = (k + 1 - self.k_state) * self.cycle_s
        status, x_new, phi, d_tdb_minus_tau_s = self.model.step(self.ekf.x,
                                                                self._grid_s(self.k_state), dt)
        st = self.ekf.apply_prediction(status, x_new, phi, dt)
        if st == EkfStatus.PROPAGATION_FAILED:
            self._cycle_status |= RecordFlag.PROPAGATION_FAILED
            self._cov_fault = True
            return
        if st == EkfStatus.NOT_PD:
            self._cycle_status |= RecordFlag.COV_NOT_PD
            self._cov_fault = True
        self.k_state = k + 1
        self.tdb_minus_tau.add(d_tdb_minus_tau_s)

    def _burn(self, k_epoch):
        """Burns due at G_k_epoch when the filter is there; a running dwell is abandoned."""
        if self.k_state != k_epoch or not self.burns.due(self._grid_s(k_epoch)):
            return
        self._cycle_status |= (flags := self.burns.execute_due(self.ekf, self._grid_s(k_epoch)))
        if flags & RecordFlag.MANOEUVRE:
            self.schedule.abort_dwell()
            self._state_changed()

    def _state_changed(self):
        """After a state change between cycles (a burn): a caching state model drops its cache."""
        getattr(self.model, "invalidate", lambda: None)()

    # ---- dwell end ---------------------------------------------------------------------------
    def _refuse(self, code, i, epoch, ratio=np.nan):
        self.log.record(epoch, i, code, ratio)
        return code

    def _end_dwell(self, rec):
        """Process the dwell that ends this cycle; its outcome is booked even if it raises."""
        i = self.schedule.target
        mid_k = self.frame.mid_k
        t_mid = self.grid_epoch(mid_k)
        itf.clear_measurement(rec, i, t_mid.sec, t_mid.frac)
        self._cycle_status |= RecordFlag.DWELL_END
        code = MeasCode.INTERNAL_FAULT       # kept if the measurement raises (strict mode off)
        try:
            code = self._dwell_measurement(i, t_mid, self._grid_s(mid_k), rec)
        finally:
            self._book_dwell(i, code)

    def _book_dwell(self, i, code):
        self._cycle_meas = code
        self.timing.report(i, code)
        if self.nav_monitor.report(i, code):
            self._navigation_fault()
        self.last_dwell_events = self.frame.n_events
        if code == MeasCode.ACCEPTED:
            self.n_accepted += 1
            self._t_last_accept_s = self._grid_s(self.k_state)
            self._cycle_status |= RecordFlag.MEAS_ACCEPTED
        else:
            self.n_rejected += 1
            self._cycle_status |= RecordFlag.MEAS_REJECTED
            if code == MeasCode.COVARIANCE_NOT_PD:
                self._cycle_status |= RecordFlag.COV_NOT_PD
        self.frame.n_events = 0

    def _dwell_measurement(self, i, t_mid, t_mid_s, rec) -> int:
        code, model, age, sigma_model, ratio = self.timing.check(i, t_mid_s)
        rec["meas_model_age_s"] = age
        if code != MeasCode.ACCEPTED:
            return self._refuse(code, i, t_mid, ratio)
        frame = self.frame
        m = frame.usable_clock()
        min_events = self.config.schedule.min_events
        if m < min_events:
            return self._refuse(MeasCode.TOO_FEW_EVENTS, i, t_mid, m / min_events)
        if not frame.complete():
            return self._refuse(MeasCode.TRAJECTORY_INCOMPLETE, i, t_mid)
        # the pulsar direction as currently estimated (catalogue direction turned by the
        # direction-error angles): the dwell's residual is against the whole state estimate
        self.directions.use_model(i, model)
        self.directions.at_epoch(i, t_mid_s)
        n_dir = self.directions.estimated(i, self.ekf.x)
        # cycle-ambiguity guard on the predicted spread at mid-dwell
        r_mid = frame.x_mid[0:3]
        meas.guard_row(n_dir, self.n_state, self._guard)
        direction_states = self.directions.fill_row(i, r_mid, self._guard)
        ratio = meas.ambiguity_ratio(frame.P_mid, self._guard, self._period_s[i],
                                     self.config.filter.ambiguity_n_sigma)
        if not ratio < 1.0:
            return self._refuse(MeasCode.CYCLE_AMBIGUITY, i, t_mid, ratio)
        prior_sigma = None               # acquisition: the H-test detection decides
        if self.config.filter.prior_aided_tracking:
            prior_sigma = meas.prior_phase_sigma_cycles(
                frame.P_mid, self._guard, self._period_s[i], sigma_model,
                meas.direction_noise_m(float(np.sqrt(r_mid @ r_mid)),
                                       self._direction_noise_mas(i, direction_states)))
        ctx = frame.context(m, n_dir, self._distance_m[i], model)
        res = self.toa[i].estimate_dwell(frame.clock[:m], ctx, result=self._toa_result,
                                         prior_sigma_cycles=prior_sigma)
        rec["meas_toa_status"] = min(int(res.status), 254)
        if not res.ok:
            self.last_toa_reason = str(res.reason)
            return self._refuse(MeasCode.TEMPLATE_MISMATCH
                                if res.status == ToaStatus.TEMPLATE_MISMATCH
                                else MeasCode.TOA_FAILED, i, t_mid)
        rec["meas_toa_sigma_s"] = res.sigma_s
        return self._update(i, res, sigma_model, t_mid, rec)

    def _update(self, i, res, sigma_model, t_mid, rec) -> int:
        """The gated, delayed EKF update with the dwell's TOA measurement."""
        frame = self.frame
        r_mid = frame.x_mid[0:3]
        meas.assemble(res.h_position, res.h_clock_bias, float(res.epoch - t_mid), self.n_state,
                      self._H)
        pos_err = self._direction_noise_mas(i, self.directions.fill_row(i, r_mid, self._H))
        R = meas.noise_variance_m2(res.sigma_s, sigma_model, float(np.sqrt(r_mid @ r_mid)), pos_err)
        st = self.ekf.update(res.z_m, self._H, R, hx=0.0, gate=True, P_ref=frame.P_mid,
                             Phi=frame.phi_acc, epoch=res.epoch, pulsar=i)
        rec["meas_z_m"] = res.z_m
        rec["meas_r_sigma_m"] = math.sqrt(R)
        if np.isfinite(self.ekf.nis):
            rec["meas_innov_m"] = float(self.ekf.y[0])
            rec["meas_innov_sigma_m"] = math.sqrt(float(self.ekf.S[0, 0]))
            rec["meas_nis"] = self.ekf.nis
        if st == EkfStatus.OK:
            self.model.invalidate()       # the state jumped: the propagated segment is stale
            return MeasCode.ACCEPTED
        if st == EkfStatus.REJECTED_GATE:
            return MeasCode.GATE          # logged by the EKF
        if st in (EkfStatus.NOT_PD, EkfStatus.S_NOT_PD):
            self._cov_fault = True
            return self._refuse(MeasCode.COVARIANCE_NOT_PD, i, t_mid)
        return self._refuse(MeasCode.TOA_FAILED, i, t_mid)

    def _direction_noise_mas(self, i, direction_states: bool) -> float:
        """Pulsar i's direction error carried in R (mas): none when it is a state."""
        if direction_states or not self.config.filter.direction_error_in_r:
            return 0.0
        return float(self.directions.pos_err_mas[i])

    # ---- telemetry ---------------------------------------------------------------------------
    def health(self) -> int:
        if self._cov_fault:
            return Health.FAULT
        P = self.ekf.P
        if math.sqrt(max(P[0, 0] + P[1, 1] + P[2, 2], 0.0)) > self.config.filter.degraded_pos_sigma_m:
            return Health.DEGRADED
        if self._grid_s(self.k_state) - self._t_last_accept_s > self.config.filter.coast_limit_s:
            return Health.COASTING
        return Health.OK

    def _fill_record(self, rec, k, status, meas_code, observing):
        fill_record(rec, self, k, status, meas_code, observing)

