"""`sim.truth.bounded_draws.Uint32Draws`: numpy's bounded integers, number for number, with the
generator's other draws interleaved (the photon generator's pattern) and handed back after."""

import numpy as np
import pytest

from sim.truth.bounded_draws import Uint32Draws

SPANS = [1, 2, 3, 7, 1000, 173_000, 8_600_000, 2**31 + 5, 4_000_000_000, 2**32 - 3, 2**33]


@pytest.mark.parametrize("seed", range(6))
def test_uint32_draws_are_numpys_integers_interleaved(seed):
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    control = np.random.default_rng(100 + seed)
    if seed % 2:                        # a 32-bit half already kept when the draws open
        assert ours.integers(0, 7, 1).tolist() == numpys.integers(0, 7, 1).tolist()
    draws = Uint32Draws(ours).open()
    for _ in range(1500):
        lam = float(control.uniform(0.0, 30.0))
        n = ours.poisson(lam)
        assert n == numpys.poisson(lam)
        low = int(control.integers(-10**6, 10**7))
        high = low + 1 + int(control.choice(SPANS))   # spans near 2^32: many rejections
        assert draws.integers(low, high, n) == numpys.integers(low, high, size=n).tolist()
        assert draws.integers(low, low + 1, 3) == numpys.integers(low, low + 1, size=3).tolist()
        assert ours.random(n).tobytes() == numpys.random(n).tobytes()
    draws.close()
    # after close the generator's own 32-bit draws go on from the same place
    assert ours.random(9, dtype=np.float32).tobytes() == numpys.random(9, dtype=np.float32).tobytes()
    assert ours.integers(0, 100, 11).tolist() == numpys.integers(0, 100, 11).tolist()


def test_other_bit_generators_draw_through_numpy():
    ours = np.random.Generator(np.random.MT19937(4))
    numpys = np.random.Generator(np.random.MT19937(4))
    draws = Uint32Draws(ours).open()
    assert draws.integers(5, 1000, 20) == numpys.integers(5, 1000, size=20).tolist()
    draws.close()
    assert ours.random(3).tobytes() == numpys.random(3).tobytes()
