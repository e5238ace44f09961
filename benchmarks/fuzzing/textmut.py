"""Seeded mutations of line-oriented text (par files, .tim files, TOML): truncation, a line
deleted, a value or one token replaced by an extreme, a byte flipped, a line duplicated."""

from __future__ import annotations

EXTREMES = ["nan", "inf", "-inf", "1e300", "-1e300", "1e-300", "-1e-300", "0", "-1", "1e30",
            "''", "true", "[1, 2]", "99999999999999999999", "\"x\"", "1e400", "-0", "1e-30",
            "3.5", "-3.5", "1e10", "2", "0x10", "1_000", ".", "--1"]


def extreme(rng) -> str:
    return EXTREMES[int(rng.integers(len(EXTREMES)))]


def split_key_value(line: str):
    """(key, separator, value) of a `key = value` or `KEY value` line, or None."""
    body = line.split("#", 1)[0]
    if "=" in body:
        key, _, value = line.partition("=")
        return key, "=", value
    parts = body.split(None, 1)
    if len(parts) == 2:
        return parts[0], " ", parts[1]
    return None


def mutate_lines(text: str, rng) -> str:
    """One random mutation of `text` (see module docstring)."""
    lines = text.splitlines()
    op = int(rng.integers(7))
    if not lines:
        return text + extreme(rng)
    i = int(rng.integers(len(lines)))
    if op == 0:                                 # truncate
        return "\n".join(lines[:i])
    if op == 1:                                 # delete a line
        del lines[i]
        return "\n".join(lines)
    if op == 2:                                 # duplicate a line
        lines.insert(i, lines[i])
        return "\n".join(lines)
    if op in (3, 4):                            # a value replaced by an extreme
        kv = split_key_value(lines[i])
        if kv is not None:
            key, sep, _ = kv
            value = extreme(rng)
            lines[i] = f"{key}= {value}" if sep == "=" else \
                f"{key} {value.strip(chr(39) + chr(34))}"
            return "\n".join(lines)
    if op == 5 and len(lines[i].split()) > 1:   # one whitespace-separated token replaced
        parts = lines[i].split()
        parts[int(rng.integers(len(parts)))] = extreme(rng)
        lines[i] = " ".join(parts)
        return "\n".join(lines)
    raw = bytearray(text.encode())              # byte flip
    raw[int(rng.integers(len(raw)))] ^= 1 << int(rng.integers(8))
    return raw.decode("utf-8", errors="replace")


def what_changed(base: str, mutated: str) -> str:
    """The first line that differs, as `line N: 'old' -> 'new'` (for the report's examples)."""
    a, b = base.splitlines(), mutated.splitlines()
    for i in range(max(len(a), len(b))):
        old = a[i] if i < len(a) else "<end>"
        new = b[i] if i < len(b) else "<end>"
        if old != new:
            a_tok, b_tok = old.split(), new.split()
            if len(a_tok) == len(b_tok) > 2 and a_tok != b_tok:    # the token that changed
                j = next(j for j in range(len(a_tok)) if a_tok[j] != b_tok[j])
                return f"line {i + 1} ({a_tok[0]}) token {j}: {a_tok[j]!r} -> {b_tok[j]!r}"
            return f"line {i + 1}: {old.strip()[:100]!r} -> {new.strip()[:100]!r}"
    return "unchanged"
