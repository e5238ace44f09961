"""numpy's bounded integer draws (`Generator.integers(low, high, size=n)`, a span below 2^32),
the same numbers from the same stream, without its ~8 us of per-call set-up.

The photon generator draws the pulse numbers of each 1000 s segment separately (23,000 small
draws a cruise, between a Poisson count and uniforms that must keep their places in the
stream). numpy (1.17 to 2.x) draws them with Lemire's method on 32-bit outputs, and PCG64's
32-bit output is the low half of a 64-bit output, its high half kept for the next 32-bit draw
(`has_uint32` / `uinteger` of the bit generator's state); 64-bit draws (uniforms, Poisson) do not
touch the kept half. `Uint32Draws` takes the 64-bit outputs itself (`random_raw`) and keeps the
half itself, from `open` to `close`; `tests/test_truth_bounded_draws.py` compares it with numpy's
own draws, interleaved with uniforms and Poisson counts, number for number.
"""

from __future__ import annotations

import numpy as np

_LOW32 = 0xFFFFFFFF


class Uint32Draws:
    """The 32-bit stream of a PCG64 `numpy.random.Generator`, between `open` and `close` (in
    between, draw no 32-bit numbers from the generator itself: no `integers`, no float32)."""

    def __init__(self, rng: np.random.Generator):
        self._rng = rng
        self._bitgen = rng.bit_generator
        self._kept = None                   # the high half of the last 64-bit output, unused
        self._own = False                   # False: another bit generator, numpy draws

    def open(self) -> "Uint32Draws":
        state = self._bitgen.state
        self._own = state["bit_generator"] == "PCG64"
        if self._own and state["has_uint32"]:
            self._kept = int(state["uinteger"])
            state["has_uint32"] = 0
            self._bitgen.state = state
        return self

    def close(self) -> None:
        """Hand the kept half back to the generator (its next 32-bit draw uses it)."""
        if self._kept is not None:
            state = self._bitgen.state
            state["has_uint32"], state["uinteger"] = 1, self._kept
            self._bitgen.state = state
            self._kept = None

    def _next(self, n: int) -> list:
        """The next n 32-bit outputs (Python ints)."""
        out = [] if self._kept is None else [self._kept]
        self._kept = None
        if n > len(out):
            for x in self._bitgen.random_raw((n - len(out) + 1) // 2).tolist():
                out.append(x & _LOW32)
                out.append(x >> 32)
        if len(out) > n:
            self._kept = out.pop()
        return out

    def integers(self, low: int, high: int, n: int) -> list:
        """`Generator.integers(low, high, size=n)` (int64, high exclusive) as Python ints."""
        if not self._own:
            return self._rng.integers(low, high, size=n).tolist()
        span = high - 1 - low               # numpy's `rng`: the closed range's width
        if n <= 0 or span == 0:
            return [low] * max(n, 0)        # numpy draws nothing for these
        if not 0 < span < _LOW32:           # numpy's 64-bit path: no 32-bit draws
            return self._rng.integers(low, high, size=n).tolist()
        excl = span + 1
        threshold = (_LOW32 - span) % excl
        draws, i, out = self._next(n), 0, []
        while len(out) < n:
            if i == len(draws):             # each rejection took one more draw
                draws += self._next(n - len(out))
            m = draws[i] * excl
            i += 1
            if (m & _LOW32) >= threshold:   # Lemire's rejection: numpy's test
                out.append(low + (m >> 32))
        return out
