"""Deliberate, stated differences between the simulated world and what the filter assumes.

`TruthMismatch` holds the switches and sizes (units in the names; from a scenario's [truth] by
`sim.scenario.specs.truth_mismatch`); `draw_mismatch(m, rng, ...)` realises them for one seed as a
`TruthRealisation` (the world draws `rng` from its own seed stream "truth_mismatch").
`TruthMismatch.idealised_world()` (or `idealised=True`) restores today's world: truth clock =
filter clock, catalogue distances, no ephemeris error, no Jupiter Shapiro delay.

- Clock: each truth clock noise coefficient (h0_s, h_minus2_hz of the scenario's [clock]) is the
  filter's times a factor drawn log-uniformly in [1/clock_factor_max, clock_factor_max].
- Distances: a pulsar with a significant parallax (PX / sigma_PX >= 5, sigma from
  PARALLAX_SIGMA_MAS) gets 1 / PX_true, PX_true ~ N(PX, sigma_PX); otherwise (DM or cluster
  distances) a log-normal factor of fractional sigma `dm_distance_frac_sigma` on the catalogue
  distance.
- Ephemeris: the truth's planet and Sun positions differ from DE421 by a smooth offset per body,
  a constant vector plus a sinusoid at the body's orbital period, each Cartesian component
  ~ N(0, (amplitude / sqrt 3)^2). The Moon takes the Earth's offset (lunar laser ranging fixes
  the geocentric Moon to metres in every release). Model and source (stated, not computed: only
  DE421 is available offline): DE-release differences of order 0.3-1 km for the Earth
  (SSB-relative, from outer-planet masses and orbits), 1-2 km for Mars a few years outside its
  ranging arc, tens of km for Jupiter (Folkner et al. 2008, IPN PR 42-178, and 2014, IPN PR
  42-196, orders of magnitude as recalled; (U)). The offset moves the bodies both in the truth's
  delay model (the Sun of the solar Shapiro delay, Jupiter of its own) and in its gravity.
- Jupiter's Shapiro delay: -2 GM_J/c^3 ln((|r| - r.n) / AU), r craft -> Jupiter (truth
  ephemeris), n the pulsar direction (Backer & Hellings 1986 eq. 4.6 with the sign for r toward
  the body); it lengthens the light time, so the truth's t_SSB - t_craft loses it.

The draws are stream-stable: every seed draws the same numbers in the same order whatever the
switches say, so switching one mismatch off leaves the others' realisations unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ephemeris.constants import AU_M, C_MPS, DAY_S, GM_M3S2, KPC_M
from ephemeris.planets import default_de421
from sim.truth.dynamics import de421_position_m

# Parallax 1-sigma (mas), stated (U): Reardon et al. 2016 for J0437-4715; others as recalled.
PARALLAX_SIGMA_MAS = {"J0437-4715": 0.09, "J0030+0451": 0.08, "J1012+5307": 0.3,
                      "B1937+21": 0.08}
ORBIT_PERIOD_DAYS = {"sun": 4332.6, "earth": 365.25, "mars": 687.0, "jupiter": 4332.6}
OFFSET_BODIES = tuple(ORBIT_PERIOD_DAYS)        # the draw order; never reorder
FOLLOWS = {"moon": "earth"}                      # bodies that take another body's offset
CLOCK_NOISE_KEYS = ("h0_s", "h_minus2_hz")


@dataclass(frozen=True)
class TruthMismatch:
    idealised: bool = False
    clock_factor_max: float = 2.0
    distance_error: bool = True
    distances_from_parallax: bool = True
    dm_distance_frac_sigma: float = 0.2
    ephemeris_offset_km: dict = field(default_factory=lambda: {
        "sun": 0.3, "earth": 1.0, "mars": 2.0, "jupiter": 20.0})
    jupiter_shapiro: bool = True

    @classmethod
    def idealised_world(cls) -> "TruthMismatch":
        return cls(idealised=True)


@dataclass
class TruthRealisation:
    clock: dict                        # the truth's clock coefficients
    distance_m: dict                   # pulsar name -> true distance (m)
    offsets: dict                      # body -> (const (3,), cos (3,), sin (3,)) in m
    jupiter_shapiro: bool

    @property
    def has_ephemeris_offset(self) -> bool:
        return any(np.any(part != 0) for parts in self.offsets.values() for part in parts)

    def _terms(self, body: str):
        body = FOLLOWS.get(body, body)
        if body not in self.offsets:
            return None
        return self.offsets[body], 2 * math.pi / (ORBIT_PERIOD_DAYS[body] * DAY_S)

    def ephemeris_offset_m(self, body: str, t_s):
        """Truth minus DE421 position of `body` at TDB s since J2000: shape t.shape + (3,)."""
        terms = self._terms(body)
        if terms is None:
            return np.zeros(np.shape(t_s) + (3,))
        (c, a, b), w = terms
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        return c + a * np.cos(w * t) + b * np.sin(w * t)

    def ephemeris_offset_rate_mps(self, body: str, t_s):
        """d/dt of `ephemeris_offset_m` (m/s)."""
        terms = self._terms(body)
        if terms is None:
            return np.zeros(np.shape(t_s) + (3,))
        (_c, a, b), w = terms
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        return w * (b * np.cos(w * t) - a * np.sin(w * t))

    def extra_delay_s(self, r_craft_m, t_s, n_hat, jupiter_position=None):
        """Jupiter's Shapiro delay at the craft (0 when switched off)."""
        if not self.jupiter_shapiro:
            return np.zeros(np.shape(t_s))
        return jupiter_shapiro_delay_s(r_craft_m, t_s, n_hat, jupiter_position)


def jupiter_shapiro_delay_s(r_craft_m, t_s, n_hat, jupiter_position=None):
    """-2 GM_J/c^3 ln((|r| - r.n)/AU), r = Jupiter (DE421) - craft; positive when behind it.
    n_hat is one direction (3,) or one per epoch (..., 3)."""
    if jupiter_position is None:

        eph = default_de421()
        jupiter_position = eph.posvel("jupiter", np.asarray(t_s, dtype=np.float64))[0]
    r = np.asarray(jupiter_position) - np.asarray(r_craft_m)
    dist = np.linalg.norm(r, axis=-1)
    r_dot_n = np.sum(r * np.asarray(n_hat, dtype=np.float64), axis=-1)
    return -2.0 * GM_M3S2["jupiter"] / C_MPS ** 3 * np.log((dist - r_dot_n) / AU_M)


def _draw_distance(m: TruthMismatch, pulsar, z: float) -> float:
    """True distance of `pulsar` from one standard normal `z`."""
    if not m.distance_error:
        return pulsar.distance_m
    px = float(pulsar.par.get_decimal("PX", 0)) if "PX" in pulsar.par else 0.0
    sigma = PARALLAX_SIGMA_MAS.get(pulsar.name)
    if m.distances_from_parallax and sigma and px / sigma >= 5.0:
        return KPC_M / max(px + sigma * z, 1e-3)
    return pulsar.distance_m * math.exp(m.dm_distance_frac_sigma * z)


def draw_mismatch(m: TruthMismatch, rng, pulsars, filter_clock: dict) -> TruthRealisation:
    """One seed's realisation of the mismatches (pulsars: iterable of ephemeris Pulsar)."""
    pulsars = list(pulsars)
    if m.idealised:
        return TruthRealisation(dict(filter_clock), {p.name: p.distance_m for p in pulsars}, {},
                                False)
    unknown = set(m.ephemeris_offset_km) - set(OFFSET_BODIES)
    if unknown:
        raise ValueError(f"truth mismatch: no ephemeris offset model for {sorted(unknown)}; "
                         f"known bodies: {', '.join(OFFSET_BODIES)} (the Moon follows the Earth)")
    clock = dict(filter_clock)
    lf = math.log(m.clock_factor_max)
    for key, u in zip(CLOCK_NOISE_KEYS, rng.uniform(-1.0, 1.0, len(CLOCK_NOISE_KEYS))):
        if key in clock and lf > 0:
            clock[key] = clock[key] * math.exp(lf * u)
    z = rng.standard_normal(len(pulsars))
    distance = {p.name: _draw_distance(m, p, float(zi)) for p, zi in zip(pulsars, z)}
    offsets = {}
    for body in OFFSET_BODIES:
        z3 = rng.standard_normal((3, 3))
        amp_km = m.ephemeris_offset_km.get(body, 0.0)
        if amp_km > 0:
            s = amp_km * 1e3 / math.sqrt(3.0)
            offsets[body] = tuple(s * z3[i] for i in range(3))
    return TruthRealisation(clock, distance, offsets, m.jupiter_shapiro)


class OffsetPositions:
    """The truth's gravity bodies: a positions source with the onboard interface (that of
    `sim.truth.dynamics.DE421Positions`: `bodies`, `gm_m3s2`, `start_s`, `end_s`, `positions_into`,
    `posvel_into`) whose bodies sit at the inner source's positions plus the realisation's
    ephemeris offsets.

    The truth's right-hand side asks for positions 17,000 times a cruise (once per DOP853 step
    for the step's 15 epochs, `positions_at`): the moved bodies' offsets are evaluated
    together, one (n_moved, 3) array expression, element by element the same operations as
    `TruthRealisation.ephemeris_offset_m` (c + a cos(w t) + b sin(w t)), so the same doubles
    (`tests/test_truth_mismatch.py` and `tests/test_truth_stage_epochs.py` compare them bit for
    bit)."""

    def __init__(self, inner, realisation: TruthRealisation):
        self.inner = inner
        self.bodies = tuple(inner.bodies)
        self.gm_m3s2 = inner.gm_m3s2
        self.start_s, self.end_s = inner.start_s, inner.end_s
        self._real = realisation
        self._moved = [i for i, b in enumerate(self.bodies) if realisation._terms(b) is not None]
        self._idx = np.array(self._moved, dtype=np.intp)
        terms = [realisation._terms(self.bodies[i]) for i in self._moved]
        shape = (len(terms), 3)
        self._c = np.array([t[0][0] for t in terms], dtype=np.float64).reshape(shape)
        self._a = np.array([t[0][1] for t in terms], dtype=np.float64).reshape(shape)
        self._b = np.array([t[0][2] for t in terms], dtype=np.float64).reshape(shape)
        self._w = np.array([t[1] for t in terms], dtype=np.float64).reshape(-1, 1)
        # buffers of `positions_into` (the right-hand side's path): made once
        self._wt, self._trig = np.empty((len(terms), 1)), np.empty((len(terms), 1))
        self._off, self._term = np.empty(shape), np.empty(shape)

    def _offsets(self, t_s: float):
        wt = self._w * t_s
        return self._c + self._a * np.cos(wt) + self._b * np.sin(wt)

    def positions_into(self, t_s: float, out) -> int:
        if self.inner.positions_into(t_s, out) != 0:
            return 1
        if self._moved:             # out[idx] += _offsets(t_s), the same operations in buffers
            wt, trig, off, term = self._wt, self._trig, self._off, self._term
            np.multiply(self._w, t_s, out=wt)
            np.multiply(self._a, np.cos(wt, out=trig), out=off)
            np.add(self._c, off, out=off)
            np.multiply(self._b, np.sin(wt, out=trig), out=term)
            np.add(off, term, out=off)
            out[self._idx] += off
        return 0

    def positions_at(self, t_s):
        """`positions_into` at many epochs at once, (n, n_bodies, 3), the same doubles (None if
        the inner source has no `positions_at` or an epoch is outside it)."""
        at = getattr(self.inner, "positions_at", None)
        out = at(t_s) if at is not None else None
        if out is None or not self._moved:
            return out
        wt = self._w * np.asarray(t_s, dtype=np.float64)[:, None, None]     # (n, n_moved, 1)
        off = self._c + self._a * np.cos(wt)
        off += self._b * np.sin(wt)
        out[:, self._idx] += off
        return out

    def posvel_into(self, t_s: float, r_out, v_out) -> int:
        if self.inner.posvel_into(t_s, r_out, v_out) != 0:
            return 1
        if self._moved:
            r_out[self._idx] += self._offsets(t_s)
            wt = self._w * t_s
            v_out[self._idx] += self._w * (self._b * np.cos(wt) - self._a * np.sin(wt))
        return 0


def delay_hooks(real: TruthRealisation | None):
    """(sun_position(ts), extra_transfer_s(r, ts, n)) of the truth's craft-to-SSB transfer, for
    `sim.truth.instrument.generate_dwell`; None for each part that is today's (DE421 Sun, no Jupiter).
    extra_transfer_s is added to t_SSB - t_craft: minus Jupiter's Shapiro delay."""
    if real is None:
        return None, None
    sun = extra = None
    if real._terms("sun") is not None:
        def sun(ts):
            return de421_position_m("sun", ts) + real.ephemeris_offset_m("sun", ts)
    if real.jupiter_shapiro:
        def extra(r, ts, n):
            jup = de421_position_m("jupiter", ts) + real.ephemeris_offset_m("jupiter", ts)
            return -jupiter_shapiro_delay_s(r, ts, n, jup)
    return sun, extra
