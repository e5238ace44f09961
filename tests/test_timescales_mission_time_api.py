"""MissionTime's small API: from_seconds, comparisons, equality and hashing, repr, concatenate.

Truth: the documented representation (integer seconds since J2000 TDB plus a fraction in
[0, 1)), so from_seconds(s) is (floor(s), s - floor(s)) by Python's math.floor; Python's data
model (== with a foreign type is False, equal objects hash alike); numpy's concatenate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ephemeris.timescales import MissionTime


@pytest.mark.parametrize("s", [0.0, 1.75, -1.25, -0.0, 1e9 + 0.5, -3e8 - 0.125])
def test_from_seconds_is_floor_and_fraction(s):
    t = MissionTime.from_seconds(s)
    assert int(t.sec) == math.floor(s) and float(t.frac) == s - math.floor(s)
    assert 0.0 <= float(t.frac) < 1.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, [0.0, math.nan]])
def test_from_seconds_refuses_non_finite(bad):
    with pytest.raises(ValueError, match="non-finite seconds"):
        MissionTime.from_seconds(bad)


def test_order_equality_hash_and_repr():
    a, b = MissionTime(10, 0.25), MissionTime(10, 0.5)
    assert a < b and a <= b and b > a and b >= a and a >= a and a <= a
    assert not (a >= b) and not (b <= a)
    assert bool(a == MissionTime(10, 0.25)) and not bool(a == b)
    assert (a == 10.25) is False and (a != "10.25") is True
    assert hash(a) == hash(MissionTime(10, 0.25)) and hash(a) != hash(b)
    assert repr(a) == "MissionTime(sec=10, frac=0.25)  # TDB"
    v = MissionTime(np.array([1, 2, 3]), np.array([0.0, 0.5, 0.25]))
    assert repr(v) == "MissionTime(shape=(3,))  # TDB" and len(v) == 3 and v.shape == (3,)
    assert bool(v[1] == MissionTime(2, 0.5))


def test_concatenate_keeps_order_and_scalars():
    parts = [MissionTime(1, 0.5), MissionTime(np.array([2, 3]), np.array([0.25, 0.0]))]
    t = MissionTime.concatenate(parts)
    assert np.array_equal(t.sec, np.concatenate([[1], [2, 3]]))
    assert np.array_equal(t.frac, [0.5, 0.25, 0.0])
