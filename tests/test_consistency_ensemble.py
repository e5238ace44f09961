"""Filter consistency over an ensemble (Bar-Shalom et al. 2001, 5.4; docs/physics.md section 8).

40 seeds of the short scenario in closed loop: truth with its own dynamics (true Cr, Gauss-Markov
unmodelled acceleration), its own clock and pulsar noise, photons from the fake instrument, the
full flight software. At each epoch the ensemble-mean NEES (9 states) and, at each dwell end, the
ensemble-mean NIS must lie inside their 95% chi-square intervals at >= 90% of the epochs.
"""

import numpy as np
import pytest

from sim.analysis import consistency as analysis

from sim.scenario import schema as scenario
from sim.loop.ensemble import run_ensemble

SEEDS = range(1, 41)


@pytest.fixture(scope="module")
def ensemble():
    return run_ensemble(scenario.load("short_consistency"), SEEDS, workers=2)


@pytest.mark.slow
def test_ensemble_nees_inside_bounds(ensemble):
    n = ensemble["n_state"]
    assert n == 9
    nees = ensemble["nees"][:, 1:]          # epoch 0 is the a priori draw itself
    assert nees.shape == (len(SEEDS), 431)
    mean, inside, frac = analysis.ensemble_fraction_inside(nees, n)
    print(f"NEES: mean {np.nanmean(mean):.2f} (dof {n}), inside at {frac:.1%} of epochs, "
          f"bounds {analysis.chi2_interval(n, len(SEEDS))}")
    assert frac >= 0.90, f"NEES inside at {frac:.1%} of epochs; mean {np.nanmean(mean):.2f}"
    # and the test has teeth: a covariance 1.5x too small in variance fails it
    _, _, frac_bad = analysis.ensemble_fraction_inside(nees * 1.5, n)
    assert frac_bad < 0.5


@pytest.mark.slow
def test_ensemble_nis_inside_bounds(ensemble):
    nis = ensemble["nis"]
    assert nis.shape[1] >= 40                # one TOA per 2e4 s dwell over 10 days
    assert np.mean(np.isfinite(nis)) > 0.95  # nearly every dwell accepted
    mean, inside, frac = analysis.ensemble_fraction_inside(nis, 1)
    print(f"NIS: mean {np.nanmean(mean):.3f}, inside at {frac:.1%} of {nis.shape[1]} epochs")
    assert frac >= 0.90, f"NIS inside at {frac:.1%} of epochs; mean {np.nanmean(mean):.2f}"


@pytest.mark.slow
def test_innovations_white(ensemble):
    """Normalised innovations of each run: autocorrelation inside +-1.96/sqrt(K) at most lags."""
    fracs = []
    for row in ensemble["innov"]:
        _, _, f = analysis.whiteness(row[np.isfinite(row)], max_lag=5)
        fracs.append(f)
    assert np.mean(fracs) >= 0.85
    # zero mean over the ensemble (no TOA bias): |mean| within 3 standard errors
    y = ensemble["innov"][np.isfinite(ensemble["innov"])]
    assert abs(y.mean()) < 3.0 / np.sqrt(y.size)
