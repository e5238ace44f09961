"""Outcome classes of one fuzzed input, and the tally (counts plus a few examples per class).

    clear_error     refused with the boundary's own error (an InputError child, one line)
    ran_ok          accepted, and the oracle agreed with the result
    traceback       any other exception (or a Python traceback on a subprocess's stderr)
    hang            a subprocess or call past its timeout
    silently_wrong  accepted, and the oracle found the result wrong
    wrong_refusal   refused although the oracle says the input was valid and equivalent to one
                    accepted (e.g. a comment added); not silent, but a wrong answer too
"""

from __future__ import annotations

import re
from collections import Counter

CLASSES = ("clear_error", "ran_ok", "traceback", "hang", "silently_wrong", "wrong_refusal")
SHOWN = ("traceback", "hang", "silently_wrong", "wrong_refusal")
MAX_EXAMPLES = 4
MAX_TEXT = 300
MAX_REASONS = 8


def reason_tag(why: str) -> str:
    """A short key grouping like reasons: the text before the first digit, bracket or quote."""
    return re.split(r"[\d\[\('\"{]", str(why), maxsplit=1)[0].strip(" :,=")[:80] or "?"


def one_line(exc: BaseException) -> bool:
    """True when an error's message is one line (what the CLI prints for a user error)."""
    return "\n" not in str(exc).strip()


class Tally:
    """Counts per outcome class, extra named counters, and up to MAX_EXAMPLES examples of each
    class that is not a plain refusal or success."""

    def __init__(self):
        self.counts = Counter()
        self.extra = Counter()
        self.examples: dict[str, list] = {}
        self.reasons: dict[str, Counter] = {}

    def add(self, cls: str, what: str = "", why: str = "") -> None:
        assert cls in CLASSES, cls
        self.counts[cls] += 1
        if cls in SHOWN:
            self.reasons.setdefault(cls, Counter())[reason_tag(why)] += 1
            shown = self.examples.setdefault(cls, [])
            if len(shown) < MAX_EXAMPLES:
                shown.append({"input": str(what)[:MAX_TEXT], "why": str(why)[:MAX_TEXT]})

    def error(self, exc: BaseException, expected: tuple, what: str) -> None:
        """A refusal: clear_error when of an expected class with a one-line message."""
        if isinstance(exc, expected) and one_line(exc):
            self.add("clear_error")
        else:
            self.add("traceback", what, f"{type(exc).__name__}: {exc}")

    def to_json(self, wall_s: float) -> dict:
        out = {k: self.counts.get(k, 0) for k in CLASSES}
        out["inputs"] = sum(out.values())
        out["wall_s"] = round(wall_s, 1)
        out.update(dict(self.extra))
        if self.examples:
            out["examples"] = self.examples
            out["reasons"] = {c: dict(r.most_common(MAX_REASONS)) for c, r in self.reasons.items()}
        return out
