"""Deliberate truth/filter mismatches (sim/truth/mismatch.py).

References: PINT's `SolarSystemShapiro.ss_obj_shapiro_delay` for Jupiter's Shapiro delay (PINT's
implementation, DE421 Jupiter from jplephem); scipy/numpy statistics for the draws.
"""

import math

import numpy as np
import pytest

from ephemeris.constants import AU_M, DAY_S, GM_M3S2, KPC_M
from ephemeris.pulsars import get_pulsar
from sim.truth import mismatch as tm

FILTER_CLOCK = {"bias_us": 0.0, "drift_ppb": 0.0, "h0_s": 1e-24, "h_minus2_hz": 1e-33}
PULSARS = [get_pulsar(n) for n in ("B1937+21", "B1821-24", "J0437-4715")]


def test_jupiter_shapiro_matches_pint():
    """Our Jupiter Shapiro delay equals PINT's formula for the same geometry, to 1e-15 s."""
    pytest.importorskip("pint")
    import astropy.constants as const
    import astropy.units as u
    from astropy.table import Column
    from pint.models.solar_system_shapiro import SolarSystemShapiro

    from ephemeris.planets import default_de421

    t = 8.6e8 + np.linspace(0, 300, 7) * DAY_S
    eph = default_de421()
    r_craft = eph.posvel("earth", t)[0] + np.array([3e9, -2e9, 1e9])
    jup = eph.posvel("jupiter", t)[0]
    for psr in PULSARS:
        n = psr.unit_vector_icrf
        ours = tm.jupiter_shapiro_delay_s(r_craft, t, n)
        t_obj = (GM_M3S2["jupiter"] * u.m ** 3 / u.s ** 2 / const.c ** 3).to(u.s)
        # PINT passes a table Column (np.sum drops its unit; the function re-attaches it)
        ref = SolarSystemShapiro.ss_obj_shapiro_delay(Column(jup - r_craft, unit=u.m),
                                                      np.tile(n, (len(t), 1)) * u.one, t_obj)
        assert np.allclose(ours, np.asarray(u.Quantity(ref).to_value(u.s)), rtol=0, atol=1e-15)
        assert np.all(np.abs(ours) < 1e-7)            # tens of ns, not more, away from the limb


def test_idealised_restores_todays_world():
    r = tm.draw_mismatch(tm.TruthMismatch.idealised_world(), np.random.default_rng(1), PULSARS,
                         FILTER_CLOCK)
    assert r.clock == FILTER_CLOCK
    assert all(r.distance_m[p.name] == p.distance_m for p in PULSARS)
    assert np.all(r.ephemeris_offset_m("earth", np.array([1e8, 2e8])) == 0)
    assert np.all(r.extra_delay_s(np.zeros((2, 3)), np.array([1e8, 2e8]), PULSARS[0].unit_vector_icrf) == 0)


def test_clock_factors_within_two_and_not_all_equal():
    m = tm.TruthMismatch()
    f = np.array([[tm.draw_mismatch(m, np.random.default_rng(s), PULSARS, FILTER_CLOCK).clock[k]
                   / FILTER_CLOCK[k] for k in tm.CLOCK_NOISE_KEYS] for s in range(400)])
    assert np.all((f >= 0.5) & (f <= 2.0))
    # log-uniform on [-ln 2, ln 2]: variance (ln 2)^2 / 3
    assert np.var(np.log(f)) == pytest.approx(math.log(2) ** 2 / 3, rel=0.2)


def test_j0437_distance_from_its_parallax():
    """1/d over seeds has the parallax's mean and sigma (6.37 +- 0.09 mas)."""
    m = tm.TruthMismatch()
    px = np.array([KPC_M / tm.draw_mismatch(m, np.random.default_rng(s), PULSARS,
                                             FILTER_CLOCK).distance_m["J0437-4715"]
                   for s in range(2000)])
    assert px.mean() == pytest.approx(6.37, abs=3 * 0.09 / math.sqrt(2000))
    assert px.std() == pytest.approx(0.09, rel=0.1)


def test_ephemeris_offsets_have_the_stated_size():
    """E|offset|^2 = 2 amplitude^2 (constant + sinusoid), Earth 1 km, Jupiter 20 km."""
    m = tm.TruthMismatch()
    t = np.linspace(8.6e8, 8.6e8 + 280 * DAY_S, 5)
    for body in ("earth", "jupiter"):
        amp = m.ephemeris_offset_km[body] * 1e3
        sq = [np.mean(np.sum(tm.draw_mismatch(m, np.random.default_rng(s), PULSARS, FILTER_CLOCK)
                             .ephemeris_offset_m(body, t) ** 2, axis=-1)) for s in range(1500)]
        assert np.mean(sq) / amp ** 2 == pytest.approx(2.0, rel=0.12)
    assert AU_M > 0


def test_offset_positions_are_the_per_body_offsets_bit_for_bit():
    """`OffsetPositions` (all moved bodies in one array expression) adds, body by body, the very
    doubles of `TruthRealisation.ephemeris_offset_m` / `ephemeris_offset_rate_mps`."""
    from sim.truth.dynamics import default_positions
    from sim.truth.mismatch import OffsetPositions, TruthMismatch, draw_mismatch

    inner = default_positions()
    real = draw_mismatch(TruthMismatch(), np.random.default_rng(5), [], {})
    grav = OffsetPositions(inner, real)
    n = len(inner.bodies)
    for t in np.linspace(8.5e8, 9.5e8, 257).tolist():
        r0, v0, r1, v1 = (np.zeros((n, 3)) for _ in range(4))
        assert inner.posvel_into(t, r0, v0) == 0
        for i, body in enumerate(inner.bodies):
            if real._terms(body) is not None:
                r0[i] += real.ephemeris_offset_m(body, t)
                v0[i] += real.ephemeris_offset_rate_mps(body, t)
        assert grav.posvel_into(t, r1, v1) == 0
        assert r1.tobytes() == r0.tobytes() and v1.tobytes() == v0.tobytes()
        p1 = np.zeros((n, 3))
        assert grav.positions_into(t, p1) == 0
        assert p1.tobytes() == r0.tobytes()
