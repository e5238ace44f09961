"""MissionTime - MissionTime of two single epochs (the scalar path) is the array path's result,
bit for bit (every run's products rest on these bits: the photon source takes 5 a cycle).
Reference: the same epochs as 1-element arrays, through numpy's int64 and float64 arithmetic,
including equal seconds, zero fractions and far epochs."""

import math

import numpy as np

from ephemeris.timescales import MissionTime


def _as_array(t: MissionTime) -> MissionTime:
    return MissionTime(np.array([int(t.sec)]), np.array([float(t.frac)]))


def test_equals_the_array_subtraction_bit_for_bit():
    rng = np.random.default_rng(20261222)
    pairs = [(MissionTime(5, 0.0), MissionTime(5, 0.0)),
             (MissionTime(-3, 0.25), MissionTime(7, 0.75)),
             (MissionTime(2**52 + 1, 0.5), MissionTime(-(2**52), 0.125))]   # rounds to float64
    for k in range(20000):
        a = MissionTime(int(rng.integers(-2**40, 2**40)), float(rng.random()))
        near = int(a.sec) + int(rng.integers(-10**6, 10**6))
        b = MissionTime(near if k % 2 else int(rng.integers(-2**40, 2**40)), float(rng.random()))
        pairs.append((a, b))
    for a, b in pairs:
        got, want = a - b, float((_as_array(a) - _as_array(b))[0])
        assert isinstance(got, np.float64)
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), (a.sec, b.sec)


def test_epochs_built_from_0d_arrays():
    a = MissionTime(np.array(10), np.array(0.5))
    assert a - MissionTime(4, 0.25) == 6.25
