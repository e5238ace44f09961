"""Ensemble consistency of the navigator (executive + EKF) with an unbiased Gaussian TOA.

30 seeds of a 10-day cruise arc: initial errors drawn from P0, TOA errors drawn from the sigma the
TOA reports (oracle, tests/test_navigator_executive.py), true pulsar directions drawn from the
catalogue position errors, truth dynamics equal to the onboard ones.
Then the full-state NEES (8 states) averaged over the seeds must lie in the chi-square 95 %
interval at >= 90 % of the measurement epochs (docs/physics.md section 8), and so must the NIS.
A failure here is the filter's; a failure only in the closed loop is the world's or the TOA's.
"""

import numpy as np
import pytest
from scipy.stats import chi2

from ephemeris.constants import DAY_S
from flightnav.status import MeasCode

from test_navigator_executive import (CYCLE_S, T0, Source, Truth, catalogue, eph,  # noqa: F401
                                     make_nav, run)

N_SEEDS = 30


@pytest.mark.slow
def test_ensemble_nees_and_nis_inside_95_percent_bounds(eph, catalogue):
    days = 10
    truth = Truth(eph, days)
    n_cycles = int(days * DAY_S / CYCLE_S)
    nees, nis = [], []
    for seed in range(N_SEEDS):
        # true pulsar directions drawn from the catalogue errors, estimated as angle states
        nav, _ = make_nav(eph, catalogue, truth, seed=1000 + seed, pos_sigma_m=5e3)
        recs = run(nav, Source(truth, per_cycle=16), n_cycles)
        ends = np.flatnonzero(recs["meas_code"] != MeasCode.NONE)
        assert np.all(recs["meas_code"][ends] != MeasCode.TOA_FAILED)
        t_rel = (recs["t_sec"][ends] - T0.sec).astype(float) + recs["t_frac"][ends]
        e = np.zeros((ends.size, 8))
        e[:, :3] = truth.position(t_rel) - recs["x"][ends, :3]
        e[:, 3:6] = truth.traj.velocity_at(t_rel) - recs["x"][ends, 3:6]
        e[:, 6:8] = 0.0 - recs["x"][ends, 6:8]          # true clock: b = d = 0
        P = recs["P"][ends][:, :8, :8]
        nees.append(np.einsum("ki,ki->k", e, np.linalg.solve(P, e[..., None])[..., 0]))
        acc = recs["meas_code"][ends] == MeasCode.ACCEPTED
        nis.append(np.where(acc, recs["meas_nis"][ends], np.nan))
    nees = np.array(nees)
    nis = np.array(nis)
    lo, hi = chi2.ppf([0.025, 0.975], N_SEEDS * 8) / N_SEEDS
    m = nees.mean(axis=0)
    print(f"NEES ensemble mean over epochs {m.mean():.2f} (8 dof), inside [{lo:.2f}, {hi:.2f}] at "
          f"{np.mean((m > lo) & (m < hi)):.0%} of {m.size} epochs")
    assert np.mean((m > lo) & (m < hi)) >= 0.9, (lo, hi, m)
    # NIS: one scalar per dwell (gate rejections are rare and left out)
    k = np.sum(np.isfinite(nis), axis=0)
    nis_m = np.nanmean(nis, axis=0)
    lo1 = chi2.ppf(0.025, k) / k
    hi1 = chi2.ppf(0.975, k) / k
    print(f"NIS ensemble mean {np.nanmean(nis):.3f}, inside bounds at "
          f"{np.mean((nis_m > lo1) & (nis_m < hi1)):.0%} of epochs")
    assert np.mean((nis_m > lo1) & (nis_m < hi1)) >= 0.9, (nis_m, lo1, hi1)
