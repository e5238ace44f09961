"""Seeded fault injection on a packet byte stream (the instrument -> FSW link).

A `FaultInjector` sits between the packet writer and the stream. For every packet it draws one
uniform number per fault kind, always all of them and in the same order, so the same seed and
spec give the same faults whatever fires; a packet then suffers at most one fault, the first
kind (in `FAULT_KINDS` order) whose draw falls below its rate:

- `drop`: the packet is not written (the driver sees a sequence-count gap);
- `truncate`: only the first k octets are written, k uniform in [7, len-1] (header intact);
- `bitflip`: one bit at a uniform position is inverted (caught by the header filter or CRC);
- `garbage`: 1..`garbage_max` random octets are written before the packet;
- `duplicate`: the packet is written twice (same sequence count);
- `stall`: the writer sleeps `stall_s` before the packet (a silent link).

`min_gap` packets after a faulted one pass clean, so that test counts can be exact (two faults
in adjacent packets can merge into one sync loss on the receiving side).

Spec strings (CLI `--faults`): comma-separated `kind=rate` and parameter `name=value` pairs,
e.g. ``bitflip=0.01,drop=0.01,stall=0.002,stall_s=0.05``; ``none`` or empty = no faults.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ephemeris.errors import InputError

FAULT_KINDS = ("drop", "truncate", "bitflip", "garbage", "duplicate", "stall")
_PARAMS = {"stall_s": float, "garbage_max": int, "min_gap": int}
# Upper limits of the parameters (why: a stall longer than a minute is a dead instrument, not a
# link fault; garbage up to one 64 KiB read; min_gap up to a million packets).
_PARAM_LIMITS = {"stall_s": 60.0, "garbage_max": 65_536, "min_gap": 1_000_000}


class FaultSpecError(InputError):
    """A fault specification string that cannot be used."""


@dataclass
class FaultSpec:
    rates: dict = field(default_factory=lambda: dict.fromkeys(FAULT_KINDS, 0.0))
    stall_s: float = 0.05
    garbage_max: int = 64
    min_gap: int = 0

    @property
    def any(self) -> bool:
        return any(r > 0 for r in self.rates.values())

    def to_string(self) -> str:
        parts = [f"{k}={self.rates[k]!r}" for k in FAULT_KINDS if self.rates[k] > 0]
        if not parts:
            return "none"
        parts += [f"stall_s={self.stall_s!r}", f"garbage_max={self.garbage_max}",
                  f"min_gap={self.min_gap}"]
        return ",".join(parts)


def parse_spec(text: str | None) -> FaultSpec:
    """`kind=rate,...` -> FaultSpec; raises FaultSpecError naming the bad item."""
    spec = FaultSpec()
    if text is None or text.strip().lower() in ("", "none"):
        return spec
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        name = name.strip().lower()
        if not sep:
            raise FaultSpecError(f"fault spec {text!r}: item {item!r} is not name=value")
        if name in FAULT_KINDS:
            try:
                rate = float(value)
            except ValueError:
                raise FaultSpecError(f"fault spec {text!r}: rate of {name!r} is {value!r}, "
                                     "not a number") from None
            if not 0.0 <= rate <= 1.0:            # also refuses NaN
                raise FaultSpecError(f"fault spec {text!r}: rate of {name!r} is {rate}, "
                                     "outside [0, 1] (a probability per packet)")
            spec.rates[name] = rate
        elif name in _PARAMS:
            try:
                v = _PARAMS[name](value)
            except ValueError:
                raise FaultSpecError(f"fault spec {text!r}: {name} = {value!r} is not a "
                                     f"{_PARAMS[name].__name__}") from None
            lo = 1 if name == "garbage_max" else 0
            if not (v == v and lo <= v <= _PARAM_LIMITS[name]):     # v == v: refuses NaN
                raise FaultSpecError(f"fault spec {text!r}: {name} = {v} out of range "
                                     f"({lo} .. {_PARAM_LIMITS[name]})")
            setattr(spec, name, v)
        else:
            raise FaultSpecError(f"fault spec {text!r}: unknown item {name!r} (fault kinds: "
                                 f"{', '.join(FAULT_KINDS)}; parameters: {', '.join(_PARAMS)})")
    return spec


class FaultInjector:
    """Applies a FaultSpec to packets on their way to a stream.

    Parameters
    ----------
    spec : FaultSpec or str
    rng : numpy.random.Generator
    sleep : callable
        Used for stalls (tests pass a recorder instead of `time.sleep`).
    """

    def __init__(self, spec, rng: np.random.Generator, sleep=time.sleep):
        self.spec = parse_spec(spec) if isinstance(spec, (str, type(None))) else spec
        self.rng = rng
        self.sleep = sleep
        self.injected = dict.fromkeys(FAULT_KINDS, 0)
        self.garbage_bytes = 0
        self.packets_in = 0
        self._clean_left = 0
        self._rates = np.array([self.spec.rates[k] for k in FAULT_KINDS])

    def apply(self, packet: bytes) -> list:
        """The chunks to write for `packet` (possibly none); may sleep first (stall)."""
        self.packets_in += 1
        u = self.rng.random(len(FAULT_KINDS))
        # the parameter draws are made every time too, so faults never shift the stream of draws
        cut_u, pos_u, n_garbage_u = self.rng.random(3)
        garbage = self.rng.integers(0, 256, size=self.spec.garbage_max, dtype=np.uint8)
        if self._clean_left > 0:
            self._clean_left -= 1
            return [packet]
        hit = np.flatnonzero(u < self._rates)
        if len(hit) == 0:
            return [packet]
        kind = FAULT_KINDS[hit[0]]
        self.injected[kind] += 1
        self._clean_left = self.spec.min_gap
        n = len(packet)
        if kind == "drop":
            return []
        if kind == "truncate":
            k = 7 + int(cut_u * (n - 8)) if n > 8 else n - 1
            return [packet[:k]]
        if kind == "bitflip":
            bit = int(pos_u * 8 * n)
            b = bytearray(packet)
            b[bit // 8] ^= 1 << (bit % 8)
            return [bytes(b)]
        if kind == "garbage":
            g = 1 + int(n_garbage_u * self.spec.garbage_max)
            self.garbage_bytes += g
            return [garbage[:g].tobytes(), packet]
        if kind == "duplicate":
            return [packet, packet]
        self.sleep(self.spec.stall_s)
        return [packet]

    def summary(self) -> dict:
        return {"packets_in": self.packets_in, "garbage_bytes": self.garbage_bytes,
                **{f"injected_{k}": v for k, v in self.injected.items()}}
