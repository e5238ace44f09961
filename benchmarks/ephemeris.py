"""Benchmark of the onboard ephemeris product against DE421 (read directly through jplephem).

Accuracy: positions and velocities of the Sun, Earth, Mars and Jupiter at dense seeded random
epochs over the window 2026-01-01 .. 2032-01-01 TDB plus every segment boundary of the product
(where independent segment fits meet). Speed: the single-body single-epoch call
`OnboardEphemeris.posvel(body, t_s)`, the flight calls `positions_into` / `posvel_into` (all
bodies), a numpy Clenshaw on preallocated arrays for comparison, and the vectorised path.

Usage: python benchmarks/ephemeris.py [--json] [--epochs N] [--seed S]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from jplephem.spk import SPK

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S, JD_J2000  # noqa: E402
from ephemeris.onboard import OnboardEphemeris  # noqa: E402
from ephemeris.planets import de421_path  # noqa: E402

ACCURACY_BODIES = ("sun", "earth", "mars", "jupiter")
SPK_CHAINS = {"sun": ((0, 10),), "earth": ((0, 3), (3, 399)), "mars": ((0, 4),),
              "jupiter": ((0, 5),)}


def jplephem_posvel(spk, body, t_s):
    """DE421 SSB position (m) and velocity (m/s), shape (N, 3), straight from jplephem."""
    days = np.floor(t_s / DAY_S)
    jd1 = JD_J2000 + days
    jd2 = (t_s - days * DAY_S) / DAY_S
    r = 0.0
    v = 0.0
    for pair in SPK_CHAINS[body]:
        p, d = spk[pair].compute_and_differentiate(jd1, jd2)
        r = r + p
        v = v + d
    return np.asarray(r).T * 1e3, np.asarray(v).T * (1e3 / DAY_S)


def accuracy(eph, n_epochs, seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(eph.start_s, eph.end_s, n_epochs)
    edges = []
    for s in eph._series:
        k = np.arange(s.nseg + 1)
        edges.append(s.origin_s + k * s.seg_len_s)
    edges = np.concatenate(edges)
    edges = edges[(edges >= eph.start_s) & (edges <= eph.end_s)]
    t = np.concatenate([t, edges, [eph.start_s, eph.end_s]])
    spk = SPK.open(str(de421_path()))
    per_body = {}
    try:
        for body in ACCURACY_BODIES:
            r, v = eph.posvel(body, t)
            r0, v0 = jplephem_posvel(spk, body, t)
            per_body[body] = (float(np.max(np.linalg.norm(r - r0, axis=1))),
                              float(np.max(np.linalg.norm(v - v0, axis=1))))
    finally:
        spk.close()
    return len(t), per_body


def per_call_us(fn, calls=20000, repeats=7):
    """Median over `repeats` of the mean time per call (us)."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(samples)


def numpy_clenshaw_us(eph, body, t_s):
    """The same single-epoch evaluation done with numpy on preallocated work arrays."""
    s = eph._s[body]
    b0 = np.zeros(3)
    b1 = np.zeros(3)
    b2 = np.zeros(3)
    tmp = np.zeros(3)

    def evaluate():
        i, x = s.segment(t_s)
        c = s.coef[i]
        b1.fill(0.0)
        b2.fill(0.0)
        x2 = 2.0 * x
        for k in range(s.n - 1, 0, -1):
            np.multiply(b1, x2, out=tmp)
            np.subtract(tmp, b2, out=tmp)
            np.add(tmp, c[:, k], out=b0)
            b2[:] = b1
            b1[:] = b0
        np.multiply(b1, x, out=tmp)
        np.subtract(tmp, b2, out=tmp)
        np.add(tmp, c[:, 0], out=b0)
        return b0

    ref = eph.posvel(body, t_s)[0]
    if not np.allclose(evaluate(), ref, rtol=0.0, atol=1e-3):
        raise AssertionError("numpy Clenshaw comparison disagrees with the product")
    return per_call_us(evaluate, calls=5000)


def speed(eph, seed):
    rng = np.random.default_rng(seed + 1)
    t_s = float(rng.uniform(eph.start_s, eph.end_s))
    scalar = {b: per_call_us(lambda b=b: eph.posvel(b, t_s)) for b in eph.bodies}
    r_out = np.empty((len(eph.bodies), 3))
    v_out = np.empty((len(eph.bodies), 3))
    positions_into_us = per_call_us(lambda: eph.positions_into(t_s, r_out), calls=5000)
    posvel_into_us = per_call_us(lambda: eph.posvel_into(t_s, r_out, v_out), calls=5000)
    numpy_pos_us = numpy_clenshaw_us(eph, "sun", t_s)
    python_pos_us = per_call_us(lambda: eph._s["sun"].pos(t_s))

    n = 100_000
    t = rng.uniform(eph.start_s, eph.end_s, n)
    rates = []
    for _ in range(3):
        t0 = time.perf_counter()
        for body in eph.bodies:
            eph.posvel(body, t)
        rates.append(len(eph.bodies) * n / (time.perf_counter() - t0))
    return {
        "scalar_call_us": max(scalar[b] for b in ACCURACY_BODIES),
        "scalar_call_us_by_body": scalar,
        "positions_into_us": positions_into_us,
        "posvel_into_us": posvel_into_us,
        "sun_position_python_clenshaw_us": python_pos_us,
        "sun_position_numpy_clenshaw_us": numpy_pos_us,
        "vector_body_epochs_per_s": statistics.median(rates),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--epochs", type=int, default=200_000, help="random accuracy epochs")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args(argv)

    eph = OnboardEphemeris.load_default()
    n_eval, per_body = accuracy(eph, args.epochs, args.seed)
    result = {
        "max_position_error_m": max(e[0] for e in per_body.values()),
        "max_velocity_error_mps": max(e[1] for e in per_body.values()),
        "position_error_m_by_body": {b: e[0] for b, e in per_body.items()},
        "velocity_error_mps_by_body": {b: e[1] for b, e in per_body.items()},
        "accuracy_epochs": n_eval,
    }
    result.update(speed(eph, args.seed))
    result["data_file"] = eph.path.name
    result["data_file_bytes"] = eph.path.stat().st_size
    result["layout_days_degree"] = {k: (v[0] / DAY_S, v[1]) for k, v in eph.segment_layout.items()}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"onboard ephemeris {eph.path.name}: {result['data_file_bytes']} bytes")
    print(f"accuracy vs DE421/jplephem over {n_eval} epochs (random + segment boundaries):")
    for b in ACCURACY_BODIES:
        print(f"  {b:8s} position {per_body[b][0]:.3e} m   velocity {per_body[b][1]:.3e} m/s")
    print(f"max position error {result['max_position_error_m']:.3e} m (limit 1 m), "
          f"max velocity error {result['max_velocity_error_mps']:.3e} m/s (limit 1e-3)")
    print(f"scalar posvel, one body one epoch: {result['scalar_call_us']:.2f} us "
          "(worst of sun/earth/mars/jupiter; limit 20)")
    for b, us in result["scalar_call_us_by_body"].items():
        print(f"  {b:8s} {us:6.2f} us")
    print(f"positions_into (all bodies): {result['positions_into_us']:.2f} us; "
          f"posvel_into: {result['posvel_into_us']:.2f} us")
    print(f"sun position only: Python-float Clenshaw "
          f"{result['sun_position_python_clenshaw_us']:.2f}"
          f" us vs numpy Clenshaw {result['sun_position_numpy_clenshaw_us']:.2f} us")
    print(f"vector path: {result['vector_body_epochs_per_s']:.3e} body-epochs/s (limit >= 1e6)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
