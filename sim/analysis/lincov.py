"""Linear covariance analysis of a scenario: the flight filter's covariance along the reference
trajectory and schedule, with no photons, and the true error covariance it implies.

The filter side is the flight's own: the state model (`flightnav.state_model.StateModel`: the
Picard propagator's STM per cycle, read off one segment per dwell-and-slew interval, and the
process noise per cycle), the scheduler (`flightnav.scheduler.Scheduler`: round robin with the
Sun exclusion, from the reference position as the flight does from its estimate), the
pulsar-direction states (`flightnav.direction_states`), the measurement row and noise
(`flightnav.measurement`, `flightnav.barycentre.delay_partials_s_per_m`), the cycle-ambiguity
guard, the timing-model validity and stated error (`flightnav.upload_covariance`), the TCM
execution covariance (`flightnav.guidance.execution_covariance`). Each dwell's TOA variance is
the Fisher bound at the expected counts (`sim.analysis.lincov_toa`); a dwell that the H-test may
refuse, or the gate reject, enters with its information times its chance of being accepted (the
expected information: a stated approximation of the random acceptance). Where detection is not
certain (a few tens of source photons or fewer) `toa_model="estimator"` takes instead the
flight estimator's simulated errors (`sim.analysis.lincov_toa_errors`): the filter's R from
the sigmas it states on the dwells it accepts, the true error's R from their actual errors,
the acceptance from the estimator and the gate at the dwell's covariances; the default
`toa_model="fisher"` keeps the Gaussian at the Fisher bound (the estimator model costs ~30 s
of CPU once per new count and did not bring the analysis closer to the Monte Carlo). The update is the
flight's delayed one (`flightnav.ekf`): applied with the mid-dwell covariance and carried to the
dwell's end through the accumulated STM, which for the linear system is exactly "update at mid
and re-propagate". The run finds the schedule first (`sim.analysis.lincov_schedule`: with no
photons it never depends on the covariance), then propagates the covariances between its events
(a dwell's mid, its end, a TCM) in batches (`sim.analysis.lincov_propagation`) and changes them
at each event.

The true error e = x - x_hat obeys, with the filter's gain K (Maybeck 1979, ch. 6; the
"consider" analysis of Bierman 1977, ch. VIII):

    time:   e <- F e + w_true                     (w_true: the world's process noise)
    update: e <- (I - K H) e - K (h_c . c + v)     (v: the TOA noise; c: consider parameters)

so its covariance is P_true = P_r + S C S^T with P_r the random part (initial error, process
noise, TOA noise, each propagated on its own so that their shares can be stated) and S = de/dc
the sensitivity to the consider parameters c (covariance C): each timing-model upload's error
(phase, F0, F1 at its fit epoch, from the ground fit's covariance: constant over the upload's
life, where the filter takes it as white noise in R) and each pulsar's distance error
(1/D, from the parallax or the DM distance's fractional sigma: the wavefront-curvature term the
filter computes with the catalogue distance). The world's clock coefficients are the filter's
times the mean of their draw, its unmodelled acceleration a Gauss-Markov process taken at its
low-frequency PSD 2 sigma^2 tau, and a fixed true SRP scale enters as its mean-square error.
Consider parameters that force the dynamics (their S gains a term each cycle): the world's
constant acceleration (deterministic: C = b b^T) and, on request, its ephemeris offsets
(`sim.analysis.lincov_ephemeris`). Not represented (stated in the README): unannounced burns
(refused), the gate's refusals when the true error outgrows the filter's, Jupiter's Shapiro
delay, glitches
and the refusals around their notices, the finite templates' own Fisher information and zero
points, the gate's selection of the state error itself (`sim.analysis.lincov_toa_errors`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ephemeris.constants import C_MPS
from flightnav import chi2
from flightnav import measurement as meas
from flightnav.barycentre import delay_partials_s_per_m
from flightnav.direction_states import DirectionStates
from flightnav.guidance import execution_covariance
from flightnav.process_noise import clock_q, snc_q
from flightnav.scheduler import Scheduler
from flightnav.state_model import StateModel
from flightnav.status import MeasCode
from flightnav.upload_covariance import model_error_sigma_s
from sim.analysis.lincov_ephemeris import reduced_forcing as ephemeris_forcing
from sim.analysis.lincov_propagation import Propagation
from sim.analysis.lincov_reference import reference_stms
from sim.analysis.lincov_schedule import EVENT_END, EVENT_MID, SunOnly, schedule_events
from sim.analysis.lincov_toa import ExpectedToa
from sim.analysis.lincov_toa_errors import dwell_noise, faint_dwell_errors

# parts of the random share of the true covariance
PART_INITIAL, PART_PROCESS, PART_TOA = 0, 1, 2
PART_NAMES = ("initial error", "process noise", "TOA noise")


@dataclass
class DwellRow:
    k_end: int
    pulsar: int
    code: int
    sigma_toa_s: float = math.nan
    sigma_model_s: float = math.nan
    weight: float = 0.0               # chance of acceptance the information is scaled by
    r_filter_m2: float = math.nan
    pos_var_reduction_m2: float = 0.0  # trace of the filter's position covariance, before - after


@dataclass
class BurnRow:
    k: int
    epoch_s: float
    x: np.ndarray
    P_filter: np.ndarray
    P_true: np.ndarray


@dataclass
class LincovResult:
    inputs: object
    t_s: np.ndarray                    # (K + 1,) cycle epochs, TDB s since J2000
    x_ref: np.ndarray                  # (K + 1, n) reference state
    P_filter: np.ndarray               # (K + 1, 9, 9) filter covariance, navigation states
    P_random: np.ndarray               # (3, K + 1, 9, 9) true random part by PART_*
    S_nav: np.ndarray                  # (K + 1, 9, m) sensitivity to the consider parameters
    consider_cov: np.ndarray           # (m, m)
    consider_groups: list              # [(name, [indices])]
    dwells: list = field(default_factory=list)
    burns: list = field(default_factory=list)
    pulsar_names: tuple = ()
    # (K + 1, 9, 9) S C S^T of the unforced consider parameters as `run_lincov` propagates it
    # (set at each update from S, carried with the covariances between); None: `consider_part`
    # computes it from S_nav
    P_consider: np.ndarray | None = None
    forced_indices: list = field(default_factory=list)   # consider columns that force the state

    @functools.cached_property
    def P_true(self) -> np.ndarray:
        """(K + 1, 9, 9) true error covariance of the navigation states (computed once)."""
        if self.P_consider is None:
            P = self.consider_part()
        else:
            P = self.P_consider.copy()
            if self.forced_indices:
                P += self.consider_part(self.forced_indices)
        P += self.P_random.sum(axis=0)
        return P

    def consider_part(self, indices=None) -> np.ndarray:
        """(K + 1, 9, 9) S C S^T: one matrix product for S C over all cycles, then one batched
        product with S^T (the einsum's sum, associated so)."""
        S = self.S_nav if indices is None else self.S_nav[:, :, indices]
        C = self.consider_cov if indices is None else self.consider_cov[np.ix_(indices, indices)]
        k, r, m = S.shape
        if m == 0:
            return np.zeros((k, r, r))
        S = np.ascontiguousarray(S)
        if np.array_equal(C, np.eye(m)):         # unit-variance parameters (the ephemeris')
            return np.matmul(S, S.transpose(0, 2, 1))
        SC = (S.reshape(k * r, m) @ C).reshape(k, r, m)
        return np.matmul(SC, S.transpose(0, 2, 1))


class _Consider:
    """Consider parameters: one (phase, F0, F1) block per upload, one 1/D per pulsar, then those
    that force the dynamics (the ephemeris offsets' terms, `sim.analysis.lincov_ephemeris`; the
    world's constant acceleration): their share S C S^T is not carried with the covariances
    (the forcing is not a congruence) but formed from S at the end (`LincovResult.P_true`)."""

    def __init__(self, inp, names, forced_groups=(), forced_cov=None):
        self.groups, blocks, self.upload_index, self.dist_index = [], [], [], []
        m = 0
        for i, ups in enumerate(inp.uploads):
            rows = []
            if inp.true.model_error_consider:
                for up in ups:
                    rows.append(m)
                    blocks.append(up.covariance)
                    m += 3
            self.upload_index.append(rows)
            if rows:
                self.groups.append((f"timing model {names[i]}",
                                    [j for r in rows for j in range(r, r + 3)]))
        for i, s in enumerate(inp.true.inv_distance_sigma_1_m):
            if s > 0:
                self.dist_index.append(m)
                blocks.append(np.array([[s * s]]))
                self.groups.append((f"distance {names[i]}", [m]))
                m += 1
            else:
                self.dist_index.append(-1)
        self.forced0 = m                  # first forced column
        for name, idx in forced_groups:
            self.groups.append((name, [m + j for j in idx]))
        if forced_cov is not None and forced_cov.size:
            blocks.append(forced_cov)
            m += forced_cov.shape[0]
        self.m = m
        self.cov = np.zeros((m, m))
        j = 0
        for b in blocks:
            d = b.shape[0]
            self.cov[j:j + d, j:j + d] = b
            j += d
        self.cov_carried = self.cov.copy()
        self.cov_carried[self.forced0:, :] = 0.0
        self.cov_carried[:, self.forced0:] = 0.0
        self.forced_indices = list(range(self.forced0, m))


class _Rows:
    """Where `_Context.end_dwell` appends its rows (a result's `dwells`, before there is one)."""

    def __init__(self, dwells):
        self.dwells = dwells


class _Dwell:
    """The running dwell's snapshot at mid (filter and true parts side by side, X[:, i] the
    covariance i; sensitivity), the STM from mid to its end and its first cycle."""

    def __init__(self, n, m):
        self.X = np.zeros((n, 4, n))
        self.S = np.zeros((n, m))
        self.phi = np.eye(n)
        self.start_k = 0


def _congruence(M, X):
    """(n, k, n): M X[:, i] M^T for each of the k matrices X[:, i] side by side, as two plain
    matrix products, (M X) then, read as (k n, n), times M^T (the rows of M X[:, i] are row a of
    block i of M X)."""
    n, k, _ = X.shape
    return ((M @ X.reshape(n, k * n)).reshape(k * n, n) @ M.T).reshape(n, k, n)


def _true_process_noise(inp, Qf, cycle_s):
    """The world's process noise over one cycle, in the filter's layout."""
    cfg, tw = inp.config, inp.true
    Qt = np.array(Qf, dtype=float)
    Qt[:6, :6] = snc_q(tw.accel_psd_m2_s3, cycle_s)
    Qt[6:8, 6:8] = clock_q(cfg.noise.clock_h0_s * tw.clock_noise_factor,
                           cfg.noise.clock_h_minus2_hz * tw.clock_noise_factor,
                           cycle_s) * C_MPS ** 2
    return Qt


@dataclass
class _Setup:
    """What the covariance run starts from: the filter's pieces on the reference, the initial
    covariances, the process noise, the schedule's scheduler and the TCM epochs."""

    ns: int                            # navigation states (8, or 9 with the SRP scale)
    n: int                             # filter states
    con: _Consider
    sched: Scheduler                   # after its first `begin_next` at cycle 0
    ctx: "_Context"
    t_s: np.ndarray                    # (K + 1,) cycle epochs
    xs: np.ndarray                     # (K + 1, n) reference states
    F: np.ndarray                      # (K, n, n) STM of each cycle
    forcing: np.ndarray | None         # (K, 6, m_e) per-cycle d[r, v]/d(ephemeris terms)
    P_init: np.ndarray                 # (4, n, n) filter's and random parts' at t0
    Qs: np.ndarray                     # (4, n, n) process noise per cycle of each
    tcm_s: list                        # TCM epochs
    names: tuple


def _setup(inp, ephemeris_for_schedule=None) -> _Setup:
    """The run's starting point; the scheduler reads the Sun through `ephemeris_for_schedule`
    (default `SunOnly` of the inputs' ephemeris)."""
    cfg = inp.config
    cycle_s = float(cfg.cycle_s)
    ns = 9 if cfg.filter.estimate_srp_scale else 8
    dirs = DirectionStates(inp.pulsars, ns, cfg.filter.direction_error_states,
                           cfg.filter.proper_motion)
    n = dirs.n_filter
    # the STMs come from `reference_stms`: the model's own per-dwell segment is not needed
    model = StateModel(dataclasses.replace(cfg, dynamics=dataclasses.replace(
        cfg.dynamics, propagate_per_dwell=False)), inp.ephemeris, n)
    sched = Scheduler(cfg.schedule, cycle_s, dirs.n_hat,
                      ephemeris_for_schedule or SunOnly(inp.ephemeris))
    n_dwell = sched.n_dwell
    names = tuple(p.name for p in inp.pulsars)
    toa = ExpectedToa(inp.templates, inp.rate_src_hz, inp.rate_bkg_hz,
                      [float(p.f0_hz) for p in inp.pulsars], n_dwell * cycle_s)
    if inp.toa_model == "estimator":
        toa.errors = faint_dwell_errors(toa, inp.templates)
    K_tot = inp.n_cycles
    x0 = np.zeros(n)
    x0[:ns] = inp.x_ref0[:ns]
    xs, F = reference_stms(model, x0, inp.t0_s, cycle_s, K_tot)
    t_s = inp.t0_s + cycle_s * np.arange(K_tot + 1)
    forced_groups, forced_cov, forcing = _forced_parameters(inp, xs, t_s, cycle_s)
    con = _Consider(inp, names, forced_groups, forced_cov)
    # P[0]: the filter's covariance; P[1 + PART_*]: the true error's random parts
    P_init = np.zeros((4, n, n))
    P_init[0, :ns, :ns] = inp.P0[:ns, :ns]
    dirs.set_prior(P_init[0])
    P_init[1 + PART_INITIAL] = P_init[0]
    if inp.true.srp_scale_error_rms is not None and ns == 9:
        P_init[1 + PART_INITIAL, 8, 8] = inp.true.srp_scale_error_rms ** 2
    Qs = np.zeros((4, n, n))
    Qs[0] = model.process_noise(cycle_s)
    Qs[1 + PART_PROCESS] = _true_process_noise(inp, Qs[0], cycle_s)
    ctx = _Context(inp, cfg, dirs, toa, con, ns, n, n_dwell, cycle_s)
    ctx.sun_m = np.asarray(inp.ephemeris.position("sun", t_s), dtype=float).reshape(-1, 3)
    tcm = [float(t) for t in cfg.guidance.tcm_epochs_s] if inp.guidance else []
    sched.begin_next(0, t_s[0], xs[0, 0:3])
    return _Setup(ns, n, con, sched, ctx, t_s, xs, F, forcing, P_init, Qs, tcm, names)


def _forced_parameters(inp, xs, t_s, cycle_s):
    """(groups, C, G (K, 6, m_f) or None) of the consider parameters that force the dynamics:
    the ephemeris offsets (if asked for) and the world's constant acceleration b, a
    deterministic vector whose mean-square share is S b b^T S^T (C = b b^T: rank one), each
    cycle adding [dt^2 / 2; dt] b."""
    parts = []
    if inp.true.ephemeris_error_km:
        g, var, G = ephemeris_forcing(inp.ephemeris, inp.true.ephemeris_error_km, xs, t_s,
                                      cycle_s)
        parts.append((g, np.diag(var), G))
    b = np.asarray(inp.true.accel_bias_mps2, dtype=float)
    if np.any(b != 0):
        G = np.zeros((len(t_s) - 1, 6, 3))
        G[:, 0:3] = 0.5 * cycle_s ** 2 * np.eye(3)
        G[:, 3:6] = cycle_s * np.eye(3)
        parts.append(([("constant acceleration", [0, 1, 2])], np.outer(b, b), G))
    if not parts:
        return (), None, None
    groups, m = [], 0
    for g, C, _ in parts:
        groups += [(name, [m + j for j in idx]) for name, idx in g]
        m += C.shape[0]
    cov = np.zeros((m, m))
    j = 0
    for _, C, _ in parts:
        cov[j:j + C.shape[0], j:j + C.shape[0]] = C
        j += C.shape[0]
    return groups, cov, np.concatenate([G for *_, G in parts], axis=2)


def tcm_execution_covariance(cfg) -> np.ndarray:
    """(3, 3) velocity covariance a TCM adds (`flightnav.guidance.execution_covariance` of the
    guidance configuration, at a zero burn)."""
    g = cfg.guidance
    return execution_covariance(np.zeros(3), g.sigma_mag_frac, g.sigma_point_rad,
                                g.sigma_fixed_mps)


def run_lincov(inp) -> LincovResult:
    """The covariance analysis of `inp` (`sim.analysis.lincov_inputs.build_inputs`)."""
    su = _setup(inp)
    ns, n, con, ctx, t_s, xs = su.ns, su.n, su.con, su.ctx, su.t_s, su.xs
    m, K_tot = con.m, len(t_s) - 1
    events = schedule_events(su.sched, t_s, xs, su.tcm_s)
    # the covariance is changed only at the events' epochs; between two of them it is propagated
    # as one batch (`sim.analysis.lincov_propagation`)
    cuts = sorted({e.epoch for e in events} | {K_tot})
    prop = Propagation(su.F, su.Qs, [0] + cuts[:-1], np.diff([0] + cuts), ns,
                       forcing=su.forcing, forcing_col0=con.forced0)
    # W: the four covariances and the consider part side by side, W[a, i n + b] = P[i][a, b],
    # then S (the layout of `Propagation.run`); X (n, 5, n), P (4, n, n), PC and S are views
    W = np.zeros((n, 5 * n + m))
    X = W[:, :5 * n].reshape(n, 5, n)
    P = X[:, :4].transpose(1, 0, 2)
    PC = X[:, 4]
    S = W[:, 5 * n:]
    P[...] = su.P_init
    out_P = np.zeros((4, K_tot + 1, 9, 9))
    out_C = np.zeros((K_tot + 1, 9, 9))
    out_S = np.zeros((K_tot + 1, 9, m))
    out_P[:, 0, :ns, :ns] = su.P_init[:, :ns, :ns]
    dw = _Dwell(n, m)
    dwells, burns = [], []
    res_rows = _Rows(dwells)
    a, i_ev, mid_epoch = 0, 0, -1
    for b in cuts:
        if b > a:
            prop.run(a, b, W, out_P, out_C, out_S)
        changed = False                # the run wrote epoch b; rewritten if an event changes it
        while i_ev < len(events) and events[i_ev].epoch == b:
            ev = events[i_ev]
            i_ev += 1
            if ev.kind == EVENT_MID:
                dw.X[:], dw.S[:] = X[:, :4], S
                mid_epoch = b
            elif ev.kind == EVENT_END:
                # the STM from mid to now: the dwell's mid starts the interval that ends here
                if a != mid_epoch:
                    raise RuntimeError(f"dwell ending at cycle {b}: no mid snapshot before it")
                dw.start_k, dw.phi = ev.start_k, prop.phi_full(b)
                if ctx.end_dwell(res_rows, b - 1, ev.target, t_s, xs, dw, X, S):
                    PC[...] = S @ con.cov_carried @ S.T
                    changed = True
            else:
                changed = True
                q_exec = tcm_execution_covariance(inp.config)
                P[0, 3:6, 3:6] += q_exec
                P[1 + PART_PROCESS, 3:6, 3:6] += q_exec
                burns.append(BurnRow(b, float(t_s[b]), xs[b].copy(), P[0].copy(),
                                     P[1:].sum(axis=0) + S @ con.cov @ S.T))
        if changed:
            out_P[:, b, :ns, :ns] = P[:, :ns, :ns]
            out_C[b, :ns, :ns] = PC[:ns, :ns]
            out_S[b, :ns] = S[:ns]
        a = b
    return LincovResult(inp, t_s, xs, out_P[0], out_P[1:], out_S, con.cov, con.groups,
                        dwells=dwells, burns=burns, pulsar_names=su.names, P_consider=out_C,
                        forced_indices=con.forced_indices)


class _Context:
    """What a dwell's end needs: the measurement, the checks and the three updates."""

    def __init__(self, inp, cfg, dirs, toa, con, ns, n, n_dwell, cycle_s):
        self.inp, self.cfg, self.dirs, self.toa, self.con = inp, cfg, dirs, toa, con
        self.ns, self.n, self.n_dwell, self.cycle_s = ns, n, n_dwell, cycle_s
        self.period_s = np.array([float(p.period_s) for p in inp.pulsars])
        self.f0_hz = np.array([float(p.f0_hz) for p in inp.pulsars])
        self.inv_d = np.array([1.0 / float(p.distance_m) if p.distance_m else 0.0
                               for p in inp.pulsars])
        self.sun_m = None              # the Sun at every cycle epoch (set by the caller)
        self.H = np.zeros(n)
        self.guard = np.zeros(n)
        self.eye = np.eye(n)
        # mean photon epoch - mid-dwell grid epoch (a dwell of an odd number of cycles)
        self.dt_epoch_s = (0.5 * n_dwell - n_dwell // 2) * cycle_s
        # the flight's innovation gate (`flightnav.ekf`): NIS against chi-square(1)'s quantile
        self.gate_threshold = float(chi2.quantile(float(cfg.filter.gate_probability), 1))

    def _upload(self, i, t_now, t_mid):
        """(index of the current upload, age s, sigma s) or (None, code) as timing.check."""
        ups = self.inp.uploads[i]
        j = max((u for u in range(len(ups)) if ups[u].deliver_s <= t_now + 1e-6), default=None)
        if j is None:
            return None, MeasCode.NO_MODEL
        up = ups[j]
        validity = (self.cfg.timing.validity_ms_s if self.inp.pulsars[i].kind == "ms"
                    else self.cfg.timing.validity_fd_s)
        end = min(up.valid_until_s, up.fit_s + validity)
        if t_mid > end or t_mid < up.valid_from_s:
            return None, MeasCode.MODEL_EXPIRED
        age = t_mid - up.fit_s
        if up.covariance is not None:
            sig = model_error_sigma_s(up.covariance, up.red_noise_q, self.f0_hz[i], age)
        else:
            sig = self.inp.catalogue_model_error[i](age)
        return j, age, sig

    def end_dwell(self, res, k, i, t_s, xs, dw, X, S) -> bool:
        """The dwell ending at cycle k on pulsar i: its row into res.dwells; X (n, 4, n) and S
        updated in place when it is accepted (True)."""
        mid_k = dw.start_k + self.n_dwell // 2
        t_mid = float(t_s[mid_k])
        row = DwellRow(k + 1, int(i), MeasCode.ACCEPTED)
        res.dwells.append(row)
        up = self._upload(i, float(t_s[k]), t_mid)
        if up[0] is None:
            row.code = up[1]
            return False
        j_up, age, sigma_model = up
        dirs, H = self.dirs, self.H
        dirs.at_epoch(i, t_mid)
        x_mid = xs[mid_k]
        n_dir = dirs.estimated(i, x_mid)
        r_mid = x_mid[0:3]
        meas.guard_row(n_dir, self.ns, self.guard)
        dirs.fill_row(i, r_mid, self.guard)
        if not meas.ambiguity_ratio(dw.X[:, 0], self.guard, self.period_s[i],
                                    self.cfg.filter.ambiguity_n_sigma) < 1.0:
            row.code = MeasCode.CYCLE_AMBIGUITY
            return False
        errors = self.toa.errors[i]       # None: Gaussian at the Fisher sigma
        if errors is None:
            w = float(self.toa.p_detect[i]) * float(self.cfg.filter.gate_probability)
        else:
            w = errors.accepted_fraction  # before the gate, which needs the row
        row.weight, row.sigma_toa_s, row.sigma_model_s = w, float(self.toa.sigma_s[i]), sigma_model
        if not w > 0.0:
            row.code = MeasCode.TOA_FAILED
            return False
        partials = delay_partials_s_per_m(r_mid, self.sun_m[mid_k], n_dir, self.inv_d[i])
        h_cb = C_MPS * (1.0 + float(n_dir @ x_mid[3:6]) / C_MPS)
        meas.assemble(-C_MPS * partials, h_cb, self.dt_epoch_s, self.ns, H)
        if dirs.fill_row(i, r_mid, H):
            pos_err = 0.0
        else:
            pos_err = dirs.pos_err_mas[i] if self.cfg.filter.direction_error_in_r else 0.0
        range_m = float(np.sqrt(r_mid @ r_mid))
        R_f = meas.noise_variance_m2(row.sigma_toa_s, sigma_model, range_m, pos_err)
        row.r_filter_m2 = R_f
        consider_model = (self.inp.true.model_error_consider
                          and self.inp.uploads[i][j_up].covariance is not None)
        if consider_model:
            # the fit's error is a consider parameter; what grows after the fit stays white
            q = self.inp.uploads[i][j_up].red_noise_q
            R_v = (C_MPS * row.sigma_toa_s) ** 2 + C_MPS ** 2 * q * max(age, 0.0) ** 3 / 3.0
        else:
            R_v = (C_MPS * row.sigma_toa_s) ** 2 + (C_MPS * sigma_model) ** 2
        R_v += (range_m * pos_err * meas.MAS_TO_RAD) ** 2
        h_c = np.zeros(self.con.m)
        if consider_model:
            a = max(age, 0.0)
            c0 = self.con.upload_index[i][j_up]
            h_c[c0:c0 + 3] = C_MPS * np.array([1.0, a, 0.5 * a * a]) / self.f0_hz[i]
        jd = self.con.dist_index[i]
        if jd >= 0:
            nr = float(n_dir @ r_mid)
            h_c[jd] = 0.5 * (nr * nr - float(r_mid @ r_mid))
        if errors is not None:
            w, R_f, R_v = self._estimator_noise(row, errors, i, dw, H, R_f, R_v, h_c)
            if not w > 0.0:
                row.code = MeasCode.TOA_FAILED
                return False
        self._update(row, dw, H, R_f / w, R_v / w, h_c, X, S)
        return True

    def _estimator_noise(self, row, errors, i, dw, H, R_f, R_v, h_c):
        """(p, R_f, R_v) of a faint dwell from the flight estimator's simulated errors and
        the gate at the mid-dwell covariances (`sim.analysis.lincov_toa_errors.dwell_noise`);
        R_f, R_v in: the Fisher forms, whose non-TOA parts are kept."""
        toa_m2 = (C_MPS * row.sigma_toa_s) ** 2
        X_m = dw.X
        hph_f = float(H @ X_m[:, 0] @ H)
        g = H @ dw.S + h_c                           # the consider parameters' innovation row
        P_r = X_m[:, 1] + X_m[:, 2] + X_m[:, 3]
        hph_t = float(H @ P_r @ H) + float(g @ self.con.cov @ g)
        other_f = R_f - toa_m2
        w, R_f, R_v = dwell_noise(errors, float(self.f0_hz[i]), other_f, R_v - toa_m2,
                                  hph_f, hph_t, self.gate_threshold)
        row.weight, row.r_filter_m2 = w, R_f
        # the TOA sigma the filter's information corresponds to (its stated R, averaged)
        row.sigma_toa_s = math.sqrt(max(R_f - other_f, 0.0)) / C_MPS if w > 0 else math.inf
        return w, R_f, R_v

    def _update(self, row, dw, H, R_f, R_v, h_c, X, S):
        """The filter's update at mid and the true parts', carried to now through the STM:
        X (n, 4, n; X[:, i] the covariance i) and S changed in place."""
        X_m = dw.X                                  # (n, 4, n) at mid
        P_m0 = X_m[:, 0]
        ph = P_m0 @ H
        K = ph / (float(H @ ph) + R_f)
        A = self.eye - K[:, None] * H[None, :]
        X_mid = _congruence(A, X_m)                 # Joseph form, the filter's gain on all parts
        KK = K[:, None] * K[None, :]
        X_mid[:, 0] += KK * R_f
        X_mid[:, 1 + PART_TOA] += KK * R_v
        X_mid[:, 0] = 0.5 * (X_mid[:, 0] + X_mid[:, 0].T)
        row.pos_var_reduction_m2 = float((P_m0[0, 0] + P_m0[1, 1] + P_m0[2, 2])
                                         - (X_mid[0, 0, 0] + X_mid[1, 0, 1] + X_mid[2, 0, 2]))
        S_mid = A @ dw.S - K[:, None] * h_c[None, :]
        phi = dw.phi
        X[:, :4] += _congruence(phi, X_mid - X_m)
        S += phi @ (S_mid - dw.S)
        X[:, 0] = 0.5 * (X[:, 0] + X[:, 0].T)
