"""Filter consistency on the default cruise itself, not only on the short one-pulsar scenario.

30 seeds of `cruise_to_mars` (the default scenario: three pulsars round-robin, Sun exclusion,
proper motion, the 50 cm2 telescope) cut to its first 40 days, each in closed loop against its
own truth (its own dynamics, clock, pulsar noise and photons). At each cycle the ensemble-mean
NEES (9 states) and at each dwell end the ensemble-mean NIS must lie inside their 95 % chi-square
intervals for 30 runs (scipy.stats.chi2, `sim.analysis.chi2_interval`) at >= 90 % of the epochs.

The test has teeth: the same runs with the filter's covariance 1.5x too small in variance (NEES
and NIS scaled by 1.5: P, and the innovation variance S for NIS) must fail the same criterion. A six-seed table could not tell the two
apart; 30 seeds can (the interval of the mean is +-0.19 around 1 for NIS).
"""

import numpy as np
import pytest

from sim import analysis, scenario
from sim.ensemble import run_ensemble

SEEDS = range(1, 31)
DAYS = 40.0


@pytest.fixture(scope="module")
def cruise_ensemble():
    scn = scenario.load_default().replace(scenario={"days": DAYS})
    return run_ensemble(scn, SEEDS, workers=2)


@pytest.mark.slow
def test_cruise_nees_inside_bounds_and_a_small_covariance_fails(cruise_ensemble):
    n = cruise_ensemble["n_state"]
    nees = cruise_ensemble["nees"][:, 1:]         # epoch 0 is the a-priori draw itself
    mean, _, frac = analysis.ensemble_fraction_inside(nees, n)
    print(f"cruise NEES: mean {np.nanmean(mean):.2f} (dof {n}), inside at {frac:.1%} of "
          f"{nees.shape[1]} epochs, bounds {analysis.chi2_interval(n, len(SEEDS))}")
    assert frac >= 0.90, f"NEES inside at {frac:.1%} of epochs; mean {np.nanmean(mean):.2f}"
    _, _, frac_small = analysis.ensemble_fraction_inside(nees * 1.5, n)
    print(f"with the covariance 1.5x too small: inside at {frac_small:.1%}")
    assert frac_small < 0.5


@pytest.mark.slow
def test_cruise_nis_inside_bounds_and_a_small_covariance_fails(cruise_ensemble):
    nis = cruise_ensemble["nis"]
    mean, _, frac = analysis.ensemble_fraction_inside(nis, 1)
    print(f"cruise NIS: mean {np.nanmean(mean):.3f}, inside at {frac:.1%} of {nis.shape[1]} "
          f"dwell epochs")
    assert frac >= 0.90, f"NIS inside at {frac:.1%} of epochs; mean {np.nanmean(mean):.3f}"
    _, _, frac_small = analysis.ensemble_fraction_inside(nis * 1.5, 1)
    print(f"with the covariance 1.5x too small: inside at {frac_small:.1%}")
    assert frac_small < 0.5
