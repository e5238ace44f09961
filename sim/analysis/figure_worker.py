"""Figures drawn by a forked worker process while the caller goes on (`xnav run`: the worker
imports matplotlib during the simulation and draws while the run writes its CSV files and OEM, on
the machine's second core).

Inside `figures_in_worker()`, a call of a function decorated `@drawable_in_worker` sends its name
and arguments to the worker and returns the figure's path at once; the worker draws the figures
in the order they were asked for, with the same function and arguments, so the files are those
drawn in process. Leaving the block waits until every figure is written and raises
`FigureWorkerError` (with the worker's traceback) if one failed or the worker died. Outside the
block (the default, and for every other caller) the functions draw in the calling process.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import multiprocessing
import signal
import traceback
from pathlib import Path

from ephemeris.errors import RunError

_worker = None          # the running worker (a _Worker) inside figures_in_worker(), else None


class FigureWorkerError(RunError):
    """A figure the worker process was asked for was not written (it failed, or the worker
    died)."""


def drawable_in_worker(func):
    """`func(path, ...) -> Path` drawn by the worker inside `figures_in_worker()`."""
    @functools.wraps(func)
    def draw(path, *args, **kwargs):
        if _worker is None:
            return func(path, *args, **kwargs)
        return _worker.submit(func, path, args, kwargs)
    return draw


def _prepare() -> None:
    """What every figure needs (`sim.analysis.plots.agg_pyplot`'s pyplot on Agg, the date axes,
    the symlog formatter), imported before the first job arrives."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.dates  # noqa: F401
    import matplotlib.pyplot  # noqa: F401
    import matplotlib.ticker  # noqa: F401


def _serve(conn) -> None:
    """The worker: draw each (module, name, path, args, kwargs) received until None, then send
    the list of failures (path, traceback text), empty when every figure was written."""
    # Ctrl-C reaches the whole process group: the caller's block stops the worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    failures = []
    try:
        _prepare()
    except Exception:
        failures.append(("matplotlib", traceback.format_exc()))
    while True:
        try:
            job = conn.recv()
        except EOFError:                       # the caller is gone: nothing to report to
            return
        if job is None:
            break
        module, name, path, args, kwargs = job
        if failures:
            continue                         # the first failure is the one reported
        try:
            getattr(importlib.import_module(module), name).__wrapped__(path, *args, **kwargs)
        except Exception:
            failures.append((str(path), traceback.format_exc()))
    conn.send(failures)
    conn.close()


class _Worker:
    def __init__(self):
        ctx = multiprocessing.get_context("fork")    # the caller's modules, no re-import
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child,), name="xnav-figures",
                                   daemon=True)
        self.process.start()
        child.close()

    def submit(self, func, path, args, kwargs) -> Path:
        self.conn.send((func.__module__, func.__name__, path, args, kwargs))
        return Path(path)

    def finish(self) -> None:
        """Wait for every figure; raise FigureWorkerError for the first failure."""
        try:
            self.conn.send(None)
            failures = self.conn.recv()
        except (EOFError, OSError, BrokenPipeError):
            self.process.join()
            raise FigureWorkerError(f"the figure worker died (exit code "
                                    f"{self.process.exitcode}); figures not written") from None
        self.process.join()
        if failures:
            path, text = failures[0]
            raise FigureWorkerError(f"figure {path} not written; in the worker:\n{text}")

    def stop(self) -> None:
        """Abandon the figures (the block raised): end the worker."""
        self.process.terminate()
        self.process.join()


@contextlib.contextmanager
def figures_in_worker():
    """Draw the `@drawable_in_worker` figures asked for in the block in a forked worker; on
    leaving, wait until all are written (FigureWorkerError if one is not)."""
    global _worker
    if _worker is not None:                    # nested: the outer block's worker draws
        yield
        return
    _worker = worker = _Worker()
    try:
        yield
    except BaseException:
        _worker = None
        worker.stop()
        raise
    _worker = None
    worker.finish()
