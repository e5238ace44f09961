"""Phase prediction for one dwell: the dwell context (clock window -> craft-TDB offsets -> SSB
delay) and the per-segment phase series ("polyco") evaluated per event.

Part of the TOA chain (`flightnav.toa`). Uploaded timing models and estimated trajectories are
data: what they cannot provide (an exception named in `MODEL_ERRORS` from the model or the
ephemeris, a non-finite value, an overlong dwell) becomes ToaStatus.BAD_MODEL with a reason.
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.timescales import MissionTime
from flightnav import barycentre as bc
from flightnav.status import ToaStatus

# What evaluating uploaded data may raise: a model missing a method or with a wrong type
# (AttributeError, TypeError), bad values or an epoch outside a table's span (ValueError,
# including ephemeris.timescales.TimeRangeError), overflow or division by zero (ArithmeticError).
MODEL_ERRORS = (AttributeError, TypeError, ValueError, ArithmeticError)


_FIT_MATRICES = {}


def _segment_fit_matrices(degree: int):
    """(Chebyshev nodes, check points, node values -> Chebyshev coefficients, Chebyshev ->
    power-basis coefficients, power Vandermonde at the check points) for one segment on u in
    [-1, 1]: computed once per degree."""
    m = _FIT_MATRICES.get(degree)
    if m is None:
        k = degree + 1
        nodes = -np.cos((2 * np.arange(k) + 1) * np.pi / (2 * k))
        check = np.linspace(-1.0, 1.0, 2 * k + 1)
        # two steps, not their product: the Chebyshev coefficients of the near-linear phase are
        # one large c1 and small rest, which the basis change then combines without cancelling
        # large numbers (the product matrix would, and loses ~10 ps on a fast pulsar)
        nodes_to_cheb = np.polynomial.chebyshev.chebfit(nodes, np.eye(k), degree)
        cheb_to_power = np.zeros((k, k))
        for j in range(k):
            pj = np.polynomial.chebyshev.cheb2poly(np.eye(k)[:, j])   # T_j in powers of u
            cheb_to_power[:len(pj), j] = pj
        vander = np.polynomial.polynomial.polyvander(check, degree)
        m = (nodes, check, nodes_to_cheb, cheb_to_power, vander)
        _FIT_MATRICES[degree] = m
    return m


class PhasePredictor:
    """Pulse phase at craft-TDB offsets x of one dwell, from the timing model and the SSB delay.

    Parameters
    ----------
    timing_model : object
        `phase(t_ssb: MissionTime) -> (cycles int64, frac float64)` and `frequency_hz(t_ssb)`
        (docs/interfaces.md, Pulsars), TDB at the SSB.
    delay : flightnav.barycentre.DelayPolynomial
        SSB delay over the dwell as a function of x.
    t_ref : MissionTime
        Craft-TDB epoch of x = 0.
    span_s : float
        Offsets covered: [0, span_s].
    segment_s : float
        Longest segment of one series (binary orbits need short segments).
    degree : int
        Series degree per segment.

    Attributes
    ----------
    status, reason : int, str
        ToaStatus.OK, or ToaStatus.BAD_MODEL if the model could not be evaluated.
    max_fit_error_cycles : float
        Largest series residual at check points between the nodes.
    """

    def __init__(self, timing_model, delay, t_ref: MissionTime, span_s: float,
                 segment_s: float = 2000.0, degree: int = 8):
        self.status = ToaStatus.OK
        self.reason = ""
        self.t_ref = t_ref
        self.span_s = float(span_s)
        self.degree = int(degree)
        n_seg = max(1, int(math.ceil(self.span_s / segment_s)))
        self.n_segments = n_seg
        self.seg_len_s = self.span_s / n_seg
        self.edges_s = np.arange(n_seg + 1) * self.seg_len_s
        self.coeffs = np.zeros((n_seg, self.degree + 1))
        self.base_frac = np.zeros(n_seg)
        self.max_fit_error_cycles = float("nan")
        self.frequency_ssb_hz = float("nan")
        self.delay_rate = float("nan")
        try:
            reason = self._build(timing_model, delay)
        except MODEL_ERRORS as exc:  # the model is uploaded data: refuse it, do not crash
            reason = f"{type(exc).__name__}: {exc}"
        if reason:
            self.status = ToaStatus.BAD_MODEL
            self.reason = f"timing model evaluation failed: {reason}"

    def _ssb_epochs(self, delay, x):
        return self.t_ref + (x + delay.evaluate(x))

    def _build(self, tm, delay) -> str:
        """Fit the per-segment series; '' when done, else why the model was refused."""
        k = self.degree + 1
        nodes_unit, check_unit, to_cheb, to_power, vander_check = _segment_fit_matrices(self.degree)
        lo = self.edges_s[:-1, None]
        half = 0.5 * self.seg_len_s
        x_nodes = lo + half * (nodes_unit[None, :] + 1.0)
        x_check = lo + half * (check_unit[None, :] + 1.0)
        x_all = np.concatenate([self.edges_s[:-1, None], x_nodes, x_check], axis=1)
        cyc, frac = tm.phase(self._ssb_epochs(delay, x_all.ravel()))
        cyc = np.asarray(cyc, dtype=np.int64).reshape(x_all.shape)
        frac = np.asarray(frac, dtype=np.float64).reshape(x_all.shape)
        if not np.all(np.isfinite(frac)):
            return "non-finite phase"
        rel = (cyc - cyc[:, :1]).astype(np.float64) + (frac - frac[:, :1])
        self.base_frac = frac[:, 0].copy()
        # Interpolation at the Chebyshev nodes, converted to the power basis of u in [-1, 1]
        # (evaluated per event by Horner: two in-place operations per degree): one fixed
        # linear map for every segment. The conversion's rounding is part of the checked error.
        np.matmul(rel[:, 1:k + 1] @ to_cheb.T, to_power.T, out=self.coeffs)
        fit = self.coeffs @ vander_check.T
        self.max_fit_error_cycles = float(np.max(np.abs(fit - rel[:, k + 1:])))
        mid = self.t_ref + 0.5 * self.span_s
        self.frequency_ssb_hz = float(np.asarray(tm.frequency_hz(mid + delay.evaluate(
            np.array(0.5 * self.span_s)))))
        eps = 1.0
        x_mid = 0.5 * self.span_s
        self.delay_rate = float((delay.evaluate(np.array(x_mid + eps))
                                 - delay.evaluate(np.array(x_mid - eps))) / (2 * eps))
        if not (np.isfinite(self.frequency_ssb_hz) and self.frequency_ssb_hz > 0):
            return "non-positive or non-finite spin frequency"
        return ""

    def fold(self, x, out):
        """Fractional phases in [0, 1) of sorted offsets x into `out` (same length).

        Horner over all events at once, each with its segment's coefficients: per event the
        same operations as segment by segment, without a loop of small array calls."""
        n = x.shape[0]
        starts = np.searchsorted(x, self.edges_s[1:-1], side="left")
        counts = np.diff(np.concatenate([[0], starts, [n]]))
        seg = np.repeat(np.arange(self.n_segments), counts)        # each event's segment
        half = 0.5 * self.seg_len_s
        u = x - (self.edges_s[:-1] + half)[seg]
        u *= 1.0 / half
        c = self.coeffs[seg]
        out[:] = c[:, -1]
        for j in range(self.degree - 1, 0, -1):
            out *= u
            out += c[:, j]
        out *= u
        out += (self.coeffs[:, 0] + self.base_frac)[seg]
        np.floor(out, out=u)
        out -= u
        return out

    def phase_cycles(self, x):
        """Phase relative to segment starts (float cycles, test/diagnostic use)."""
        x = np.asarray(x, dtype=np.float64)
        s = np.clip((x / self.seg_len_s).astype(np.int64), 0, self.n_segments - 1)
        u = (x - self.edges_s[s]) / (0.5 * self.seg_len_s) - 1.0
        out = np.empty_like(x)
        for j in np.unique(s):
            m = s == j
            out[m] = np.polynomial.polynomial.polyval(u[m], self.coeffs[j]) + self.base_frac[j]
        return out


class DwellContext:
    """What the navigator knows about one dwell, turned into the event -> phase mapping.

    Parameters
    ----------
    t0 : MissionTime
        Scenario start epoch (tau = TDB there; clock readings count from it).
    start_clock_ns, end_clock_ns : int
        Dwell window on the onboard clock; events outside it are refused.
    clock_bias_s, clock_drift : float
        Estimated clock bias at `start_clock_ns` and drift.
    tdb_minus_tau_start_s : float
        Estimated accumulated TDB - tau at the dwell start.
    einstein_rate : float or sequence
        d(TDB - tau)/dTDB over the dwell (or polynomial coefficients [a1, a2, ...]).
    positions : callable
        positions(offsets_s (K,)) -> (r_craft_m (K,3), r_sun_m (K,3)), estimated SSB positions at
        craft-TDB offsets from the dwell start (the navigator's propagated state, the onboard
        ephemeris).
    n_hat : ndarray (3,), distance_m : float
        Pulsar direction (SSB, ICRF) and distance.
    timing_model : object
        The timing-model manager's current model.
    n_delay_nodes, segment_s, degree : int, float, int
        Delay nodes, polyco segment length and degree.
    max_span_s : float
        Longest dwell accepted (bounds the polyco's size).
    """

    def __init__(self, t0, start_clock_ns, end_clock_ns, clock_bias_s, clock_drift,
                 tdb_minus_tau_start_s, einstein_rate, positions, n_hat, distance_m,
                 timing_model, n_delay_nodes=16, segment_s=2000.0, degree=8,
                 max_span_s=1.0e6):
        self.status = ToaStatus.OK
        self.reason = ""
        self.start_clock_ns = int(start_clock_ns)
        self.end_clock_ns = int(end_clock_ns)
        self.clock_drift = float(clock_drift)
        self.rate_poly = np.atleast_1d(np.asarray(einstein_rate, dtype=np.float64))
        self.n_hat = np.asarray(n_hat, dtype=np.float64)
        self.inv_distance_m = 1.0 / float(distance_m) if distance_m and distance_m > 0 else 0.0
        self.predictor = None
        try:
            reason = self._set_up(t0, clock_bias_s, tdb_minus_tau_start_s, positions, timing_model,
                                  n_delay_nodes, segment_s, degree, max_span_s)
        except MODEL_ERRORS as exc:  # bad uploads or estimates: a status, never a crash
            reason = f"{type(exc).__name__}: {exc}"
        if reason:
            self.status = ToaStatus.BAD_MODEL
            self.reason = f"dwell set-up failed: {reason}"
        elif self.predictor.status != ToaStatus.OK:
            self.status, self.reason = self.predictor.status, self.predictor.reason

    def _set_up(self, t0, clock_bias_s, tdb_minus_tau_start_s, positions, timing_model,
                n_delay_nodes, segment_s, degree, max_span_s) -> str:
        """Reference epoch, span, delay polynomial, partials and predictor; '' or why not."""
        if self.end_clock_ns <= self.start_clock_ns:
            return "dwell end not after its start"
        self.t_ref = bc.reference_epoch(t0, self.start_clock_ns, clock_bias_s,
                                        tdb_minus_tau_start_s)
        span = bc.clock_to_tdb_offsets(np.array([self.end_clock_ns], dtype=np.int64),
                                       self.start_clock_ns, self.clock_drift,
                                       self.rate_poly)[0]
        self.span_s = float(span) * (1.0 + 1e-12) + 1e-9
        if not self.span_s <= max_span_s:
            return f"dwell of {self.span_s:.6g} s exceeds {max_span_s:.6g} s"
        nodes = bc.chebyshev_nodes(self.span_s, n_delay_nodes)
        r, rs = positions(nodes)
        r = np.asarray(r, dtype=np.float64)
        rs = np.asarray(rs, dtype=np.float64)
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(rs))):
            return "non-finite estimated positions"
        self.delay = bc.DelayPolynomial(self.span_s, nodes, r, rs, self.n_hat,
                                        self.inv_distance_m)
        x_mid = 0.5 * self.span_s
        r_mid, rs_mid = positions(np.array([x_mid]))
        self.r_mid_m = np.asarray(r_mid, dtype=np.float64).reshape(3)
        self.partials_s_per_m = bc.delay_partials_s_per_m(
            self.r_mid_m, np.asarray(rs_mid).reshape(3), self.n_hat, self.inv_distance_m)
        self.predictor = PhasePredictor(timing_model, self.delay, self.t_ref, self.span_s,
                                        segment_s=segment_s, degree=degree)
        return ""

