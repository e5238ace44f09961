"""`sim.analysis.figure_worker`: figures drawn by a forked worker are the in-process ones, and
the block ends only once every figure is written; a failure in the worker is raised."""

import numpy as np
import pytest

from sim.analysis import figure_worker, plots
from sim.analysis.figure_worker import FigureWorkerError, figures_in_worker


def _figure(path):
    t = np.linspace(0.0, 30.0, 500)
    err = np.c_[np.sin(t), np.cos(t), t / 30.0]
    return plots.error_figure(path, t, err, np.ones_like(err), ["a", "b", "c"], "km", "test")


def test_the_worker_draws_the_same_png(tmp_path):
    here = _figure(tmp_path / "here.png")
    with figures_in_worker():
        there = _figure(tmp_path / "there.png")
        assert figure_worker._worker is not None
    assert figure_worker._worker is None
    assert there.read_bytes() == here.read_bytes()


def test_a_failure_in_the_worker_is_raised_when_the_block_ends(tmp_path):
    with pytest.raises(FigureWorkerError, match="missing_dir"):
        with figures_in_worker():
            _figure(tmp_path / "missing_dir" / "x.png")
    assert figure_worker._worker is None


def test_an_error_in_the_block_stops_the_worker(tmp_path):
    with pytest.raises(KeyError):
        with figures_in_worker():
            worker = figure_worker._worker
            raise KeyError("x")
    assert not worker.process.is_alive()
