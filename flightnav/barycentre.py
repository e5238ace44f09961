"""Barycentring onboard: photon clock readings -> TDB at the craft -> TDB at the SSB.

Two steps, both vectorised over the events of one dwell and pure numpy:

1. Clock to craft TDB (`clock_to_tdb_offsets`). The onboard clock reads
   R = tau - tau0 + b(tau) in integer ns (docs/interfaces.md, Time); with the estimated bias
   b_ref at the reference reading R_ref and drift d, tau - tau_ref = (R - R_ref)/(1 + d). TDB
   at the craft follows from the accumulated TDB - tau of the estimated trajectory, which the
   caller supplies as its value at the reference and a low-order polynomial in the offset
   (docs/physics.md section 2). Offsets are float64 seconds from a `MissionTime` reference epoch.
2. Craft TDB to SSB TDB (`ssb_delay_s`, `DelayPolynomial`): first-order Roemer n.r/c, the
   wavefront-curvature (parallax) term ((n.r)^2 - |r|^2)/(2 c D) and the solar Shapiro term
   2 T_sun ln((|s| + n.s)/AU), s the craft position relative to the Sun (PINT's convention,
   docs/physics.md section 1). The delay is evaluated exactly at Chebyshev nodes of the dwell from the
   estimated craft and Sun positions and fitted by a Chebyshev series, so the per-event cost is
   one series evaluation; `DelayPolynomial.max_fit_error_s` reports the fit residual at check
   points.

`delay_partials_s_per_m` gives d(delay)/dr for the measurement Jacobian: n/c plus the parallax
partial (n (n.r) - r)/(c D) plus the (tiny) Shapiro partial.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import AU_M, C_MPS, T_SUN_S
from ephemeris.timescales import MissionTime


def chebyshev_nodes(span_s: float, n: int) -> np.ndarray:
    """n Chebyshev points of the first kind mapped onto [0, span_s] (increasing)."""
    k = np.arange(n)
    x = -np.cos((2 * k + 1) * np.pi / (2 * n))
    return 0.5 * span_s * (x + 1.0)


def _to_unit(x, span_s):
    return 2.0 * np.asarray(x, dtype=np.float64) / span_s - 1.0


def chebyshev_fit(offsets_s, values, span_s: float, degree: int) -> np.ndarray:
    """Chebyshev coefficients (degree+1, ...) of `values` sampled at `offsets_s` in [0, span_s]."""
    return np.polynomial.chebyshev.chebfit(_to_unit(offsets_s, span_s), values, degree)


# -- step 1: clock reading to craft TDB ------------------------------------------------------------

def reference_epoch(t0: MissionTime, ref_clock_ns: int, clock_bias_s: float,
                    tdb_minus_tau_ref_s: float) -> MissionTime:
    """Craft TDB (MissionTime) of the clock reading `ref_clock_ns`.

    tau_ref - tau0 = R_ref - b_ref and TDB_ref = t0 + (tau_ref - tau0) + (TDB - tau)_ref, with t0
    the scenario start epoch (where tau = TDB). The integer part of R_ref is carried in whole
    seconds so no precision is lost over a long mission.
    """
    ref = int(ref_clock_ns)
    whole_s, rem_ns = divmod(ref, 1_000_000_000)
    return MissionTime(t0.sec + np.int64(whole_s),
                       t0.frac + (rem_ns * 1e-9 - clock_bias_s + tdb_minus_tau_ref_s))


def clock_to_tdb_offsets(clock_ns, ref_clock_ns: int, clock_drift: float, tdb_minus_tau_poly,
                         out=None):
    """Craft-TDB offsets (s) of events from the TDB epoch of `ref_clock_ns`.

    Parameters
    ----------
    clock_ns : ndarray of int64
        Onboard clock readings of the events.
    ref_clock_ns : int
        Reference reading (the dwell's start, usually); its TDB is `reference_epoch(...)`.
    clock_drift : float
        Estimated clock drift d = db/dtau (s/s) over the dwell.
    tdb_minus_tau_poly : sequence of float
        Coefficients [a1, a2, ...] of (TDB - tau)(t) - (TDB - tau)(t_ref) = a1 x + a2 x^2 + ...,
        x the TDB offset (a1 is the Einstein rate of docs/physics.md section 2, about 1e-8).
    out : ndarray of float64, optional
        Output buffer (same length as clock_ns).

    Returns
    -------
    ndarray of float64
        TDB offsets x of each event from the reference epoch (s).
    """
    if out is None:
        out = np.empty(np.shape(clock_ns), dtype=np.float64)
    np.subtract(clock_ns, np.int64(ref_clock_ns), out=out, casting="unsafe")
    out *= 1e-9 / (1.0 + clock_drift)              # out = tau - tau_ref
    a = np.asarray(tdb_minus_tau_poly, dtype=np.float64)
    if a.size == 1 or (a.size > 1 and not np.any(a[1:] != 0.0)):
        out *= 1.0 / (1.0 - a[0])                  # x = dtau + a1 x, solved exactly
    elif a.size and np.any(a != 0.0):
        # x = dtau + P(x): one fixed-point pass from x = dtau is exact to |a1|^2 x ~ 1e-11 s;
        # the second pass brings it to rounding.
        dtau = out.copy()
        for _ in range(2):
            acc = np.full_like(out, a[-1])
            for c in a[-2::-1]:
                acc *= out
                acc += c
            acc *= out
            np.add(dtau, acc, out=out)
    return out


# -- step 2: craft TDB to SSB TDB ------------------------------------------------------------------

def ssb_delay_s(r_m, r_sun_m, n_hat, inv_distance_m: float):
    """t_SSB - t_craft (s) for craft SSB positions r_m (..., 3) and Sun positions r_sun_m (..., 3).

    Roemer n.r/c + parallax ((n.r)^2 - |r|^2)/(2 c D) + Shapiro 2 T_sun ln((|s| + n.s)/AU),
    s = r - r_sun. `inv_distance_m` is 1/D (0 for a pulsar at infinity).
    """
    r = np.asarray(r_m, dtype=np.float64)
    n = np.asarray(n_hat, dtype=np.float64)
    nr = r @ n
    rr = np.einsum("...i,...i->...", r, r)
    s = r - np.asarray(r_sun_m, dtype=np.float64)
    s_norm = np.sqrt(np.einsum("...i,...i->...", s, s))
    ns = s @ n
    return (nr / C_MPS + (nr * nr - rr) * (0.5 * inv_distance_m / C_MPS)
            + 2.0 * T_SUN_S * np.log((s_norm + ns) / AU_M))


def delay_partials_s_per_m(r_m, r_sun_m, n_hat, inv_distance_m: float) -> np.ndarray:
    """d(t_SSB - t_craft)/dr (s/m), shape (3,): n/c + (n (n.r) - r)/(c D) + Shapiro partial."""
    r = np.asarray(r_m, dtype=np.float64).reshape(3)
    n = np.asarray(n_hat, dtype=np.float64).reshape(3)
    s = r - np.asarray(r_sun_m, dtype=np.float64).reshape(3)
    s_norm = float(np.sqrt(s @ s))
    shapiro = 2.0 * T_SUN_S * (s / s_norm + n) / (s_norm + float(n @ s))
    return n / C_MPS + (n * float(n @ r) - r) * (inv_distance_m / C_MPS) + shapiro


class DelayPolynomial:
    """The SSB delay over one dwell as a Chebyshev series in the craft-TDB offset.

    Parameters
    ----------
    span_s : float
        Dwell length covered, offsets in [0, span_s].
    node_offsets_s : ndarray (K,)
        Offsets where the positions were evaluated (use `chebyshev_nodes(span_s, K)`).
    r_nodes_m, r_sun_nodes_m : ndarray (K, 3)
        Estimated craft and Sun SSB positions at the nodes.
    n_hat : ndarray (3,)
        Unit vector SSB -> pulsar (ICRF).
    inv_distance_m : float
        1/D of the pulsar.
    degree : int
        Series degree (<= K - 1).
    """

    def __init__(self, span_s, node_offsets_s, r_nodes_m, r_sun_nodes_m, n_hat, inv_distance_m,
                 degree=None):
        self.span_s = float(span_s)
        x = np.asarray(node_offsets_s, dtype=np.float64)
        degree = len(x) - 1 if degree is None else int(degree)
        d = ssb_delay_s(r_nodes_m, r_sun_nodes_m, n_hat, inv_distance_m)
        self.delay_nodes_s = d
        self.coeffs = chebyshev_fit(x, d, self.span_s, degree)
        self.max_fit_error_s = float(np.max(np.abs(self.evaluate(x) - d)))
        self.n_hat = np.asarray(n_hat, dtype=np.float64)
        self.inv_distance_m = float(inv_distance_m)

    def evaluate(self, offsets_s, out=None):
        """Delay (s) at craft-TDB offsets (Clenshaw recurrence)."""
        u = _to_unit(offsets_s, self.span_s)
        c = self.coeffs
        b1 = np.zeros_like(u)
        b2 = np.zeros_like(u)
        two_u = 2.0 * u
        for ck in c[:0:-1]:
            b1, b2 = two_u * b1 - b2 + ck, b1
        res = u * b1 - b2 + c[0]
        if out is not None:
            out[...] = res
            return out
        return res
