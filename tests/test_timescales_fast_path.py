"""MissionTime's scalar fast path (one epoch, scalar seconds) against the array path.

`MissionTime(sec, frac)` and `MissionTime + seconds` of a single epoch normalise in Python
arithmetic; the results must be those of the array code (`_normalise`, the array `__add__`) bit
for bit, with the same types (int64 scalar seconds, 0-d float64 fraction), on random inputs and
on the boundaries: fractions at and around whole numbers, -0.0, tiny negatives that round up to
1.0, the largest magnitudes the fast path takes and the first it hands back.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ephemeris import timescales as ts
from ephemeris.timescales import MissionTime


def _bits(x) -> bytes:
    return struct.pack("<d", float(x))


def _array_parts(sec, frac):
    """The array path: `_normalise` on 1-element arrays (never the scalar fast path)."""
    s, f = ts._normalise(np.array([sec], dtype=np.int64), np.array([frac], dtype=np.float64))
    return int(s[0]), float(f[0])


def _array_add(t: MissionTime, seconds):
    """`__add__` of the array path on a 1-element copy of the epoch."""
    ta = MissionTime(np.array([int(t.sec)], dtype=np.int64), np.array([float(t.frac)]))
    r = ta + np.array([seconds], dtype=np.float64)
    return int(r.sec[0]), float(r.frac[0])


def _check_same(t: MissionTime, sec, frac):
    assert type(t.sec) is np.int64 and isinstance(t.frac, np.ndarray)
    assert t.frac.shape == () and t.frac.dtype == np.float64
    assert int(t.sec) == sec
    assert _bits(t.frac) == _bits(frac)
    assert 0.0 <= float(t.frac) < 1.0


BOUNDARY_FRACS = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 5e-324, -5e-324,
                  -1e-17, -1e-16, -5.551115123125783e-17, 1.0 - 2 ** -53, -(1.0 - 2 ** -53),
                  np.nextafter(1.0, 2.0), np.nextafter(1.0, 0.0), 2.0, -2.0, 86400.5, 1e9 + 0.25,
                  2 ** 52 - 0.5, -(2 ** 52) + 0.5, 3.99e15 + 0.5, -3.99e15, 4.0e15, 4.1e15,
                  -4.1e15, 1e18, -1e18]
BOUNDARY_SECS = [0, 1, -1, 852_076_800, -852_076_800, 2 ** 62, -(2 ** 62),
                 2 ** 63 - 10 ** 16, -(2 ** 63) + 10 ** 16]


@pytest.mark.parametrize("sec", BOUNDARY_SECS)
@pytest.mark.parametrize("frac", BOUNDARY_FRACS)
def test_construction_fast_path_equals_array_path_at_boundaries(sec, frac):
    _check_same(MissionTime(sec, frac), *_array_parts(sec, frac))
    _check_same(MissionTime(np.int64(sec), np.float64(frac)), *_array_parts(sec, frac))


@settings(max_examples=3000, deadline=None)
@given(st.integers(-(2 ** 62), 2 ** 62),
       st.floats(allow_nan=False, allow_infinity=False, min_value=-1e17, max_value=1e17))
def test_construction_fast_path_equals_array_path(sec, frac):
    _check_same(MissionTime(sec, frac), *_array_parts(sec, frac))


@settings(max_examples=3000, deadline=None)
@given(st.integers(-(2 ** 40), 2 ** 40), st.floats(0.0, 1.0, exclude_max=True),
       st.one_of(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e17,
                           max_value=1e17),
                 st.integers(-10 ** 12, 10 ** 12),
                 st.sampled_from(BOUNDARY_FRACS)))
def test_add_fast_path_equals_array_path(sec, frac, seconds):
    t = MissionTime(sec, frac)
    _check_same(t + seconds, *_array_add(t, seconds))
    _check_same(seconds + t, *_array_add(t, seconds))
    _check_same(t - seconds, *_array_add(t, -float(seconds)))
    _check_same(t + np.float64(seconds), *_array_add(t, seconds))


def test_add_of_whole_nanoseconds_over_a_mission_equals_array_path():
    """The cycle grid's epochs: t0 + whole seconds + whole ns, as `CycleGrid.epoch` forms them."""
    rng = np.random.default_rng(25)
    t0 = MissionTime(852_076_800, 0.123456789)
    for k in rng.integers(0, 10 ** 7, 2000):
        whole_s, rem_ns = divmod(int(k) * 2_500_000_000_123, 1_000_000_000)
        frac = float(t0.frac) + rem_ns * 1e-9
        _check_same(MissionTime(t0.sec + np.int64(whole_s), t0.frac + rem_ns * 1e-9),
                    *_array_parts(int(t0.sec) + whole_s, frac))
        _check_same(t0 + rem_ns * 1e-9, *_array_add(t0, rem_ns * 1e-9))


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")   # the array path's, as before
def test_non_finite_still_raises_and_arrays_still_take_the_array_path():
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError):
            MissionTime(0, bad)
        with pytest.raises(ValueError):
            MissionTime(0, 0.0) + bad
    t = MissionTime(np.array([1, 2]), np.array([0.5, 1.5]))
    assert t.shape == (2,) and list(t.sec) == [1, 3] and list(t.frac) == [0.5, 0.5]
    t1 = MissionTime(np.array(5), np.array(0.25))          # 0-d arrays: array path, same types
    assert type(t1.sec) is np.int64 and t1.frac.shape == ()


def test_adding_seconds_to_an_epoch_array_with_one_fraction_keeps_the_array_path():
    """An array of seconds with one shared fraction (sec shape (n,), frac 0-d) plus scalar
    seconds: each epoch moves, as the normalising array path does (regression: the one-epoch fast
    path once took it for a single epoch and failed on int() of an array)."""
    t = MissionTime(np.array([10, 20, 30], dtype=np.int64), 0.25)
    u = t + 1.5
    np.testing.assert_array_equal(u.sec, [11, 21, 31])
    np.testing.assert_array_equal(np.broadcast_to(u.frac, (3,)), [0.75, 0.75, 0.75])
