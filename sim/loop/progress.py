"""A progress bar for long runs (stderr)."""

from __future__ import annotations

import logging
import sys
import time


def show_cache_builds(stream=None) -> None:
    """Print the cache-miss builds (`sim.truth.disk_cache.BUILD_LOG`) as `xnav: ...` lines, so
    that a first run is not silent while PINT or the ground's templates build. Idempotent."""
    log = logging.getLogger("xnav.build")
    if any(getattr(h, "_xnav_builds", False) for h in log.handlers):
        return
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(logging.Formatter("xnav: %(message)s"))
    handler._xnav_builds = True
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False


class ProgressBar:
    """`update(done, total[, days_done, total_days])` on stderr: redrawn in place on a terminal,
    every 10 % otherwise. With days (an ensemble), the bar moves by simulated days, so it advances
    while members run, and the line also counts finished members."""

    def __init__(self, label: str, stream=None, width: int = 32):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self._t0 = time.perf_counter()
        self._last = 0.0
        self._last_pct = -10
        self._tty = getattr(self.stream, "isatty", lambda: False)()
        self._drawn = False

    def update(self, done: int, total: int, days_done: float | None = None,
               total_days: float | None = None) -> None:
        now = time.perf_counter()
        by_days = days_done is not None and total_days
        num, den = (days_done, total_days) if by_days else (done, total)
        frac = 0.0 if den <= 0 else min(1.0, num / den)
        pct = int(100 * frac)
        finished = done >= total
        if self._tty and now - self._last < 0.1 and not finished:
            return
        if not self._tty and pct < self._last_pct + 10 and not finished:
            return
        self._last, self._last_pct = now, pct
        n = int(self.width * frac)
        line = f"{self.label} [{'#' * n}{'.' * (self.width - n)}] {pct:3d}% {now - self._t0:5.1f} s"
        if by_days:
            line += f"  {done}/{total} members, {days_done:.1f}/{total_days:.1f} days"
        self.stream.write(("\r" + line) if self._tty else (line + "\n"))
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn and self._tty:
            self.stream.write("\n")
            self.stream.flush()
