"""Run figures on synthetic data: files are written and are PNGs."""

import numpy as np

from sim.analysis import plots


def test_run_figures_written(tmp_path):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 30, 300)
    s = 5 + 20 * np.exp(-t / 3)
    sig = np.stack([s, s, s], axis=1)
    err = rng.normal(size=(300, 3)) * sig
    files = plots.run_figures(tmp_path, t, err, sig, err * 1e-3, sig * 1e-3, err[:, :1] * 0.01,
                              sig[:, :1] * 0.01, t[::10], rng.chisquare(1, 30),
                              np.arange(30) % 7 != 0, nis_bounds=(0.6, 1.5), gate=15.1,
                              title="synthetic")
    assert [f.name for f in files] == ["position_error.png", "velocity_error.png",
                                       "clock_error.png", "nis.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f.stat().st_size > 10_000
