"""The snapshot solution's chi-square is that of its own residuals (m - 3 degrees of freedom).

Five pulsars, the clock known: the returned position x and integer cycles N give residuals
lambda_i (N_i + phi_i) - n_i . x (m), lambda_i = c P_i; their chi-square with the given sigmas,
computed here from that definition, must be the solution's `chi2`, with dof = 2. Tolerance 2e-6
relative: ranges of 1.6e11 m carry 3e-5 m of rounding against residuals of ~100 m.
"""

import numpy as np

from ephemeris.constants import AU_M, C_MPS
from flightnav.snapshot import SnapshotSolver
from flightnav.status import SnapshotStatus


def test_solution_chi2_is_the_chi2_of_its_residuals():
    rng = np.random.default_rng(4)
    n = rng.standard_normal((5, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    periods = np.array([0.00155780, 0.00305432, 0.00575745, 0.00525575, 0.03339])
    lam = C_MPS * periods
    r_true = np.array([1.1, -0.4, 0.2]) * AU_M
    sigma_m = 300.0
    rho = n @ r_true + rng.standard_normal(5) * sigma_m
    phase = rho / lam
    sig = np.full(5, sigma_m) / lam
    sol = SnapshotSolver().solve(n, periods, phase, sig, r_true + 2e3, np.eye(3) * 5e3 ** 2,
                                 estimate_clock=False)
    assert sol.status == SnapshotStatus.OK and sol.dof == 2
    frac = phase - np.floor(phase)
    res = lam * (sol.cycles + frac) - n @ sol.position_m
    chi2 = float(np.sum((res / sigma_m) ** 2))
    assert 0.0 < chi2 and abs(sol.chi2 - chi2) <= 2e-6 * chi2, (sol.chi2, chi2)
