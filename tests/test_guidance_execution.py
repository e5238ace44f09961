"""Manoeuvre execution error: flight covariance formula vs the truth's direct sampling.

Independence: flightnav.guidance.execution_covariance is a closed-form covariance; the truth
(sim.truth.burn_execution) never uses it: it scales the burn, rotates it with scipy's exact Rodrigues
rotation and adds a fixed vector. The check is statistical: whitened by the flight covariance,
the sample covariance of N draws must be the identity within 5 standard errors (sqrt(2/N) on the
diagonal, sqrt(1/N) off it, Gaussian sampling theory); a deliberately wrong covariance must fail
the same test (the check has power).
"""

import numpy as np
import pytest

from flightnav.guidance import execution_covariance
from sim.truth.burn_execution import ExecutionErrorModel, draw_executed_dv

N_DRAWS = 200_000


def _whitened_stats(samples, mean_expected, cov):
    chol = np.linalg.cholesky(cov)
    z = np.linalg.solve(chol, (samples - samples.mean(axis=0)).T).T
    s = z.T @ z / (len(z) - 1)
    mean_z = np.linalg.solve(chol, samples.mean(axis=0) - mean_expected)
    return s, mean_z


def _within_sampling_error(s, n):
    tol = 5.0 * np.where(np.eye(3, dtype=bool), np.sqrt(2.0 / n), np.sqrt(1.0 / n))
    return bool(np.all(np.abs(s - np.eye(3)) <= tol))


@pytest.mark.parametrize("dv, model", [
    (np.array([1.2, -0.4, 1.5]), ExecutionErrorModel(0.02, 0.015, 0.003)),
    (np.array([0.0, 0.05, 0.0]), ExecutionErrorModel(0.05, 0.03, 0.001)),
    (np.array([-7.0, 3.0, 0.5]), ExecutionErrorModel(0.005, 0.002, 0.0)),
])
def test_sample_covariance_matches_flight_formula(dv, model):
    """Sample covariance of 2e5 truth draws = the flight covariance (5 sigma), and the sample
    mean = the commanded dv shortened by the second-order pointing bias sigma_point^2 |dv|."""
    rng = np.random.default_rng(14)
    samples = draw_executed_dv(dv, model, rng, N_DRAWS)
    cov = execution_covariance(dv, model.sigma_mag_frac, model.sigma_point_rad,
                               model.sigma_fixed_mps)
    mag = np.linalg.norm(dv)
    mean_expected = dv * (1.0 - model.sigma_point_rad ** 2)
    s, mean_z = _whitened_stats(samples, mean_expected, cov)
    assert _within_sampling_error(s, N_DRAWS), s
    assert np.all(np.abs(mean_z) <= 5.0 / np.sqrt(N_DRAWS))
    assert mag > 0


def test_check_rejects_a_wrong_covariance():
    """Pointing read as a total angle (per-axis sigma / sqrt 2) or the magnitude term dropped:
    the same statistic fails."""
    dv = np.array([1.2, -0.4, 1.5])
    model = ExecutionErrorModel(0.02, 0.015, 0.003)
    samples = draw_executed_dv(dv, model, np.random.default_rng(3), N_DRAWS)
    for wrong in (execution_covariance(dv, 0.02, 0.015 / np.sqrt(2.0), 0.003),
                  execution_covariance(dv, 0.0, 0.015, 0.003)):
        s, _ = _whitened_stats(samples, dv, wrong)
        assert not _within_sampling_error(s, N_DRAWS)


def test_zero_errors_and_zero_burn():
    """No error: executed == commanded exactly. No burn: only the fixed error, isotropic."""
    dv = np.array([0.3, 0.2, -0.1])
    rng = np.random.default_rng(0)
    assert np.array_equal(draw_executed_dv(dv, ExecutionErrorModel(), rng), dv)
    cov0 = execution_covariance(np.zeros(3), 0.1, 0.1, 0.002)
    assert np.allclose(cov0, 0.002 ** 2 * np.eye(3), rtol=0, atol=1e-18)
    z = draw_executed_dv(np.zeros(3), ExecutionErrorModel(0.1, 0.1, 0.002), rng, 50_000)
    assert np.allclose(z.std(axis=0), 0.002, rtol=0.02)
    with pytest.raises(ValueError, match="sigma_point_rad"):
        ExecutionErrorModel(0.01, -1.0, 0.0)
