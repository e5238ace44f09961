"""The checks of scenario keys that are not a range (`Key.check`): value -> error text or None.

A range is declared on the key itself (`Key.lo`, `Key.hi`), in the key's unit; these are the
other rules, each written once for every key that uses it.
"""

from __future__ import annotations

from sim.scenario.limits import PULSAR_NAMES


def positive(v):
    return None if v > 0 else "must be > 0"


def non_negative(v):
    return None if v >= 0 else "must be >= 0"


def probability(v):
    """Strictly between 0 and 1 (a gate probability of 0 or 1 gates nothing or everything)."""
    return None if 0.0 < v < 1.0 else "must be in (0, 1)"


def one_of(*options, quoted: bool = True):
    """The value is one of `options` (named in the error as Python literals, or bare names)."""
    names = ", ".join(map(repr, options) if quoted else options)

    def check(v):
        return None if v in options else f"must be one of {names}"
    return check


def plain_name(v):
    """A name that is one plain folder name (the run's output folder is out/<name>/): no path
    separator, no leading dot (so neither '.' nor '..'), no control character, at most 100
    characters; a name `../../elsewhere/x` would otherwise write outside out/."""
    if not v or len(v) > 100:
        return "must be 1 to 100 characters"
    if "/" in v or "\\" in v or v.startswith(".") or any(ord(c) < 32 or ord(c) == 127 for c in v):
        return "must be a plain folder name (no '/', '\\', leading '.', or control character)"
    return None


def divides_one_second_ns(v):
    """A time quantum in ns that tiles a second exactly, so clock readings stay integers."""
    return None if v > 0 and 1_000_000_000 % v == 0 else "must be > 0 and divide 1e9 ns exactly"


def pulsar_list(v):
    if not v:
        return "must name at least one pulsar"
    bad = [p for p in v if p not in PULSAR_NAMES]
    if bad:
        return f"unknown pulsar(s) {bad}; known: {', '.join(PULSAR_NAMES)}"
    if len(set(v)) != len(v):
        return "names a pulsar twice"
    return None


def gap_list(v):
    for g in v:
        if len(g) != 2 or not (0 <= g[0] < g[1]):
            return f"each gap must be [start_day, end_day] with 0 <= start < end, got {g}"
    return None


def non_negative_days(v):
    return None if all(d >= 0 for d in v) else "days must be >= 0"


def dwell_indices(v):
    return None if all(i >= 0 for i in v) else "dwell indices must be >= 0"
