"""`[truth] cr_from_prior`: each seed's true SRP scale is a draw from the filter's prior.

Reference: scipy.stats (Kolmogorov-Smirnov against N(1, initial_srp_scale_sigma)); the world's
own `srp_scale_true` and truth force model carry the drawn value.
"""

import numpy as np
from scipy import stats

from sim.scenario import schema as scenario
from sim.scenario.specs import truth_spec
from sim.truth.world import build_world, true_cr


def _scale(scn, cr):
    f, t = scn.filter, scn.truth
    return cr * t.area_to_mass_m2_kg / (f.cr_apriori * f.area_to_mass_m2_kg)


def test_true_srp_scales_over_seeds_follow_the_filters_prior():
    base = scenario.load_default()
    assert base.truth.cr_from_prior
    scales = np.array([_scale(base, true_cr(truth_spec(base.replace(scenario={"seed": s}))))
                       for s in range(1, 401)])
    sigma = base.filter.initial_srp_scale_sigma
    p = stats.kstest(scales, "norm", args=(1.0, sigma)).pvalue
    print(f"400 seeds: mean {scales.mean():.4f}, sd {scales.std(ddof=1):.4f}, KS p {p:.3f}")
    assert p > 1e-3
    assert len(np.unique(scales)) == len(scales)          # a draw per seed, not one shared


def test_off_keeps_the_scenario_cr_and_the_world_uses_the_draw():
    base = scenario.load_default().replace(scenario={"days": 1.0})
    off = base.replace(truth={"cr_from_prior": False})
    assert true_cr(truth_spec(off)) == off.truth.cr
    w = build_world(truth_spec(base))
    cr = true_cr(truth_spec(base))
    assert w.force.cr == cr and cr != base.truth.cr
    assert np.isclose(w.srp_scale_true, _scale(base, cr))
