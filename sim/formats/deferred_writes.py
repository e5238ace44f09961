"""File writers whose calls inside a `writes_deferred()` block run when the block ends, in the
order they were made: `xnav run` hands its figures to the figure worker first
(`sim.analysis.figure_worker`) and formats its CSV files and OEM while the worker draws.

A deferred call returns None; its arguments are kept as given (the caller does not change them
in between). The block's end runs every queued call, also when the block raised (the files it
wrote before the failure are written, as without the block), and re-raises.
"""

from __future__ import annotations

import contextlib
import functools

_queue = None           # the queued (func, args, kwargs) inside writes_deferred(), else None


def deferrable(func):
    """`func(...)` queued inside `writes_deferred()`, called at once outside it."""
    @functools.wraps(func)
    def write(*args, **kwargs):
        if _queue is None:
            return func(*args, **kwargs)
        _queue.append((func, args, kwargs))
        return None
    return write


@contextlib.contextmanager
def writes_deferred():
    """Queue the `@deferrable` writes made in the block; run them in order when it ends."""
    global _queue
    if _queue is not None:                     # nested: the outer block runs them
        yield
        return
    _queue = queue = []
    try:
        yield
    finally:
        _queue = None
        for func, args, kwargs in queue:
            func(*args, **kwargs)
