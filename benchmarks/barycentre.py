"""Barycentring accuracy of the flight code against an independent direct evaluation.

For craft at 1, 5 and 30 AU from the SSB (moving at 20 km/s) and the pulsars B1937+21 and
J0437-4715 (the nearest: largest wavefront curvature), a 1e5 s dwell:

- flight: `flightnav.barycentre.DelayPolynomial` built from the craft and Sun positions at its
  Chebyshev nodes, evaluated at 20000 event epochs;
- independent: long-double evaluation at each event epoch of the exact spherical-wavefront
  geometry (D - |D n - r|)/c plus the solar Shapiro delay written with the angle
  as PINT does, -2 T_sun ln((r_os - r_os cos(theta))/AU) with the observer-to-Sun vector, with
  the Sun from DE421 at every epoch. (The difference of the two lengths is rationalised to
  avoid cancelling two 1e20 m numbers; no series expansion.)

Also the clock-reading -> craft-TDB step: readings generated in integer/long-double arithmetic
from known TDB offsets, converted back by `flightnav.barycentre.clock_to_tdb_offsets`.

Prints max_delay_error_ns (target <= 10 ns) and max_clock_to_tdb_error_ns.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import AU_M, C_MPS, GM_SUN_M3S2  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from ephemeris.planets import default_de421  # noqa: E402
from ephemeris.pulsars import get_pulsar  # noqa: E402
from ephemeris.timescales import utc_to_mission  # noqa: E402
from flightnav import barycentre as bc  # noqa: E402

DWELL_S = 1.0e5
N_EVENTS = 20000


def independent_delay_s(r, rsun, n, dist):
    """Long-double exact geometry + Shapiro (observer-to-Sun form)."""
    r = r.astype(np.longdouble)
    n = n.astype(np.longdouble)
    d = np.longdouble(dist)
    c = np.longdouble(C_MPS)
    p = d * n - r
    # D - |D n - r| rationalised, (D^2 - |D n - r|^2) / (D + |D n - r|), with |n| = 1: exact
    # geometry without the catastrophic cancellation of two 1e20 m lengths.
    nr = np.sum(r * n, axis=-1)
    rr = np.sum(r * r, axis=-1)
    geo = (2 * d * nr - rr) / (d + np.sqrt(np.sum(p * p, axis=-1))) / c
    obj = rsun.astype(np.longdouble) - r                   # observer -> Sun
    rr = np.sqrt(np.sum(obj * obj, axis=-1))
    rcos = np.sum(obj * n, axis=-1)
    t_sun = np.longdouble(GM_SUN_M3S2) / c ** 3
    shapiro = -2 * t_sun * np.log((rr - rcos) / np.longdouble(AU_M))
    return geo - shapiro


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    configure_astropy()
    eph = default_de421()
    t0 = float(utc_to_mission("2027-03-01T00:00:00").to_seconds())
    rng = np.random.default_rng(7)
    worst = 0.0
    cases = {}
    wall = time.perf_counter()
    for name in ("B1937+21", "J0437-4715"):
        psr = get_pulsar(name)
        n = psr.unit_vector_icrf
        for dist_au in (1.0, 5.0, 30.0):
            # position in a random direction, 20 km/s in another
            u = rng.standard_normal(3)
            u /= np.linalg.norm(u)
            w = rng.standard_normal(3)
            w -= (w @ u) * u
            w /= np.linalg.norm(w)
            r0 = dist_au * AU_M * u
            v = 2.0e4 * w

            def craft(x):
                return r0 + np.asarray(x)[..., None] * v

            def sun(x):
                return eph.posvel("sun", t0 + np.asarray(x))[0]
            nodes = bc.chebyshev_nodes(DWELL_S, 16)
            poly = bc.DelayPolynomial(DWELL_S, nodes, craft(nodes), sun(nodes), n,
                                      1.0 / psr.distance_m)
            x = np.sort(rng.random(N_EVENTS)) * DWELL_S
            flight = poly.evaluate(x)
            indep = independent_delay_s(craft(x), sun(x), n, psr.distance_m)
            err_ns = float(np.max(np.abs(flight.astype(np.longdouble) - indep))) * 1e9
            cases[f"{name}@{dist_au:g}AU"] = err_ns
            worst = max(worst, err_ns)
    # clock -> TDB: readings from known offsets with bias/drift and an Einstein rate
    drift, rate = 3e-11, -5.5e-9
    x_true = np.sort(rng.random(N_EVENTS)).astype(np.longdouble) * np.longdouble(DWELL_S)
    ref_ns = 123_456_789_012_345_678
    dtau = x_true - np.longdouble(rate) * x_true                    # tau - tau_ref
    reading = np.longdouble(ref_ns) + dtau * (1 + np.longdouble(drift)) * np.longdouble(1e9)
    clock_ns = np.rint(reading).astype(np.int64)
    x_back = bc.clock_to_tdb_offsets(clock_ns, ref_ns, drift, [rate])
    # compare against the exact inverse of the rounded readings
    dtau_r = (clock_ns.astype(np.longdouble) - np.longdouble(ref_ns)) / np.longdouble(1e9) / (
        1 + np.longdouble(drift))
    x_exact = dtau_r / (1 - np.longdouble(rate))
    clock_err_ns = float(np.max(np.abs(x_back.astype(np.longdouble) - x_exact))) * 1e9
    out = {
        "max_delay_error_ns": worst,
        "delay_error_ns_by_case": cases,
        "max_clock_to_tdb_error_ns": clock_err_ns,
        "dwell_s": DWELL_S,
        "events_per_case": N_EVENTS,
        "wall_s": time.perf_counter() - wall,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"max delay error vs independent evaluation: {worst:.3f} ns (target <= 10 ns)")
        for k, val in cases.items():
            print(f"  {k:22s} {val:.3f} ns")
        print(f"max clock -> TDB error: {clock_err_ns:.4f} ns")
    return 0


if __name__ == "__main__":
    sys.exit(main())
