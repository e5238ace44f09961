"""One scenario key declared once: kind, default, unit, range and meaning together.

Every key of every scenario table is a `Key`; the loader (`sim.scenario.schema`), the coercion
(`sim.scenario.coerce`) and docs/scenarios.md (`sim.scenario.doc`) all read these declarations,
so a unit or a limit is written in one place. A range (`lo`, `hi`) is checked and reported in the
key's own unit; a check that is not a range (`check`, from `sim.scenario.checks`) is given apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


class _Required:
    """The default of a key that every scenario must give."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()
UNITLESS = "-"      # the unit of a pure number, a flag, a name or a list of names


@dataclass(frozen=True)
class Key:
    """A scenario key.

    kind: float, int, str, bool, or the name of a list kind ("vec3", "floatlist", "intlist",
    "strlist", "gaplist", "manoeuvres", "commands"; see `sim.scenario.coerce`).
    unit: the unit of the value (and of `lo` / `hi`), or UNITLESS.
    lo, hi: the range, lo <= v <= hi (lo < v when `lo_open`); for a "vec3" `hi` bounds the
    vector's norm, for a "floatlist" the range holds for every value.
    check: value -> error text or None, for a rule that is not a range.
    only_for: the trajectory kinds that use the key (None: all); a file of another kind that
    gives it is refused.
    required_for: the trajectory kinds whose complete file must give the key (None: all that
    use it; (): none, the key may always be left out).
    """

    kind: object
    default: object
    unit: str
    meaning: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    check: Callable[[object], str | None] | None = None
    only_for: tuple[str, ...] | None = None
    required_for: tuple[str, ...] | None = None

    def __post_init__(self):
        if self.kind == "vec3":
            ok = self.lo is None
        elif self.lo is None and self.hi is None:
            ok = True
        else:
            ok = self.kind in (float, int, "floatlist") and None not in (self.lo, self.hi)
        if not ok:
            raise ValueError(f"no range of kind {self.kind!r} is lo={self.lo}, hi={self.hi}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def applies_to(self, trajectory_kind) -> bool:
        """Whether a scenario of this trajectory kind may give the key."""
        return self.only_for is None or trajectory_kind in self.only_for

    def required_in_file_of(self, trajectory_kind) -> bool:
        """Whether a complete file (one without `extends`) of this trajectory kind must give it."""
        kinds = self.only_for if self.required_for is None else self.required_for
        return kinds is None or trajectory_kind in kinds

    def problem(self, value) -> str | None:
        """Why a coerced value is refused (its range first, then its check), or None."""
        if self.hi is not None:
            msg = self._range_problem(value)
            if msg:
                return msg
        return self.check(value) if self.check is not None else None

    def _range_problem(self, value) -> str | None:
        unit = "" if self.unit == UNITLESS else self.unit
        if self.kind == "vec3":
            if len(value) != 3:
                return f"must be a list of 3 numbers, got {len(value)}"
            norm = math.sqrt(sum(x * x for x in value))
            if norm <= self.hi:
                return None
            return f"|{list(value)}| = {norm:.6g} {unit} exceeds the limit {self.hi:g} {unit}"
        if self.kind == "floatlist":
            if all(self._inside(x) for x in value):
                return None
            left = "(" if self.lo_open else "["
            return f"every value must be in {left}{self.lo:g}, {self.hi:g}] {unit}"
        if self._inside(value):
            return None
        u = f" {unit}" if unit else ""
        left = ">" if self.lo_open else ">="
        return f"{value!r} is out of range: must be {left} {self.lo:g}{u} and <= {self.hi:g}{u}"

    def _inside(self, v) -> bool:
        return (v > self.lo if self.lo_open else v >= self.lo) and v <= self.hi


class Section(dict):
    """One table of a scenario file: its keys (name -> Key, in file order) and its meaning."""

    def __init__(self, meaning: str, keys: dict[str, Key]):
        super().__init__(keys)
        self.meaning = meaning
