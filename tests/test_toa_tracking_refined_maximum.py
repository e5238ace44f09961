"""A tracked TOA is the likelihood's maximum, not the search grid's best point.

Reference: PriorTracker._refine's docstring ("Newton ascent in (theta, a) from the grid
maximum, theta held in the window and a in [0, alpha_max]"): the tracked (theta, a) maximises
log L(theta, a) = sum log(1 + a (f(phi - theta) - 1)) locally, which scipy.optimize's bounded
L-BFGS-B, started from the tracked point on the same template, confirms: it finds no better
point nearby. The dwell is a faint one of the tracking tests' kind (~20 source and ~94
background counts of B1821-24, prior sigma 0.005 cycles), drawn with fixed seeds; the first
seeds whose dwell the detection refuses and tracking locks are used. Written for seed 7's
survivor toa_tracking.py:161 (the refinement skipped).
"""

import numpy as np
from scipy.optimize import minimize

from ephemeris.pulsars import get_pulsar
from flightnav.status import ToaStatus
from flightnav.toa import PulseTemplate, ToaEstimator, ToaResult
from sim.ground.templates import draw_profile_phases


def test_tracked_theta_and_share_are_the_local_maximum_of_the_likelihood():
    profile = get_pulsar("B1821-24").profile
    tpl = PulseTemplate.from_profile(profile)
    est = ToaEstimator(tpl, max_events=4096)
    found = 0
    for seed in range(40, 200):
        rng = np.random.default_rng(seed)
        theta0 = 0.005 * rng.standard_normal()
        ph = np.concatenate([draw_profile_phases(profile, rng.poisson(20.0), rng) + theta0,
                             rng.random(rng.poisson(94.0))]) % 1.0
        res = ToaResult()
        est.estimate_phases(ph, res, prior_sigma_cycles=0.005)
        if res.status != ToaStatus.TRACKED:
            continue

        def neg_ll(p):
            return -float(np.sum(np.log1p(p[1] * (tpl.evaluate((ph - p[0]) % 1.0) - 1.0))))

        start = np.array([res.theta_cycles, res.pulsed_fraction])
        a_max = 0.999 / (1.0 - tpl.f_min) if tpl.f_min < 1 else 0.999
        opt = minimize(neg_ll, start, method="L-BFGS-B",
                       bounds=[(start[0] - 0.01, start[0] + 0.01), (0.0, a_max)],
                       options={"ftol": 1e-15, "gtol": 1e-12})
        # tolerances: the tracker stops its ascent once a step gains < 1e-9 in log L; a theta
        # within 5 % of the tracked sigma (~0.002 cycles) of scipy's and a share within 5e-3
        assert neg_ll(start) - opt.fun < 1e-4, (seed, start, opt.x)
        assert abs(opt.x[0] - start[0]) < 0.05 * res.sigma_theta_cycles, (seed, opt.x)
        assert abs(opt.x[1] - start[1]) < 5e-3, (seed, opt.x)
        found += 1
        if found == 3:
            break
    assert found == 3
