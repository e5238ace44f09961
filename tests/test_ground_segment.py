"""Ground segment: WLS-fitted uploads and their covariance (sim/ground/timing_fit.py).

Truth: PINT's phase table (sim/truth/pint_phase.py, independent of the catalogue model the ground fits
against), no red noise, so the true parameter offsets are zero to PINT-vs-ours (< 1 ns). The
checks are statistical over many seeds, with chi-square bounds from scipy.
"""

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("pint")

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.pulsars import get_pulsar  # noqa: E402
from ephemeris.timescales import utc_to_mission  # noqa: E402
from sim.ground import timing_fit as gs  # noqa: E402
from sim.truth import pint_phase as pt  # noqa: E402

N_SEEDS = 150
EXTRAP_DAYS = (0.0, 60.0, 180.0)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    import os

    old = os.environ.get("XNAV_CACHE_DIR")
    os.environ["XNAV_CACHE_DIR"] = str(tmp_path_factory.mktemp("xnav_cache"))
    psr = get_pulsar("B1937+21")
    fit = utc_to_mission("2026-11-01T00:00:00")
    timing = gs.ground_timing(psr)
    truth = pt.truth_phase_table(pt.catalogue_par_path(psr.name), fit - (timing.span_days + 2) * DAY_S,
                                 fit + 200 * DAY_S)
    out = []
    for seed in range(N_SEEDS):
        up = gs.earn_upload(psr, truth, fit, np.random.default_rng(seed))
        t = up.fit_epoch + np.array(EXTRAP_DAYS) * DAY_S
        _, f_up = up.model.phase(t)
        _, f_tr = truth.phase(t)
        d = (f_up - f_tr + 0.5) % 1.0 - 0.5
        out.append((up, d, up.phase_variance_cycles2(t)))
    if old is None:
        os.environ.pop("XNAV_CACHE_DIR")
    else:
        os.environ["XNAV_CACHE_DIR"] = old
    return out


def test_fitted_parameters_consistent_with_covariance(runs):
    """sum over seeds of p^T C^-1 p (true p = 0) is chi-square with 3 N dof: inside its 99.9%
    interval."""
    chi2 = sum(float(up.params @ np.linalg.solve(up.covariance, up.params)) for up, _, _ in runs)
    dof = 3 * len(runs)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], dof)
    print(f"parameter chi2 {chi2:.1f} for {dof} dof")
    assert lo < chi2 < hi


def test_extrapolated_phase_error_matches_covariance(runs):
    """At 0, 60, 180 days after the fit the phase error over seeds has the predicted variance
    (chi-square with N dof inside its 99.9% interval) and the prediction grows with age."""
    d = np.array([r[1] for r in runs])
    var = np.array([r[2] for r in runs])
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], len(runs))
    for j, days in enumerate(EXTRAP_DAYS):
        chi2 = float(np.sum(d[:, j] ** 2 / var[:, j]))
        print(f"{days:5.0f} d: predicted sigma {np.sqrt(var[0, j]) / runs[0][0].f0_hz * 1e9:.1f} ns,"
              f" chi2 {chi2:.1f} / {len(runs)}")
        assert lo < chi2 < hi, days
    assert np.all(np.diff(var[0]) > 0)
    assert var[0, -1] > 4 * var[0, 0]


def test_upload_is_delivered_after_its_latency(runs):
    up = runs[0][0]
    assert up.delivered_at - up.fit_epoch == pytest.approx(gs.ground_timing(get_pulsar("B1937+21"))
                                                           .latency_days * DAY_S)
    assert up.n_toas == 27


def test_a_glitch_inside_the_ground_span_is_fitted_out(tmp_path, monkeypatch):
    """A microglitch (dF/F 9.5e-12, B1821-24's size) 200 days before the fit epoch: PINT's phase
    (independent of the fitted catalogue model) plus the glitch's phase ramp
    (`PulsarTruth` with that one glitch, no red noise). With the glitch column the uploads'
    phase errors 30 days after the fit are consistent with their stated sigmas (mean square
    inside the chi-square(N)/N 99.9 % interval, scipy); without it they are off by far more
    (the test that fails on a ground fit that ignores glitches)."""
    from sim.truth.pulsars import PulsarTruth

    monkeypatch.setenv("XNAV_CACHE_DIR", str(tmp_path))
    psr = get_pulsar("B1821-24")
    fit = utc_to_mission("2026-11-01T00:00:00")
    timing = gs.ground_timing(psr)
    start = fit - (timing.span_days + 2) * DAY_S
    table = pt.truth_phase_table(pt.catalogue_par_path(psr.name), start, fit + 40 * DAY_S)
    t_g = float((fit - 200 * DAY_S).to_seconds())
    glitch = PulsarTruth(psr, np.random.default_rng(0), float(start.to_seconds()),
                         float((fit + 40 * DAY_S).to_seconds()), noise_scale=0.0,
                         glitches=[(t_g, 9.5e-12)])
    truth = pt.NoisyTruth(table, glitch)
    n = 40
    z_fit, z_ignored = [], []
    for seed in range(n):
        toas = gs.simulate_toas(truth, fit, timing, np.random.default_rng(seed))
        t = fit + 30 * DAY_S
        _, f_tr = truth.phase(t)
        for glitches, out in (([t_g], z_fit), ((), z_ignored)):
            up = gs.fit_upload(psr, toas, timing.toa_sigma_s, 0.0, glitch_epochs_s=glitches)
            _, f_up = up.model.phase(t)
            d = (float(f_up) - float(f_tr) + 0.5) % 1.0 - 0.5
            out.append(d / np.sqrt(up.phase_variance_cycles2(t)))
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n) / n
    ms_fit, ms_ignored = np.mean(np.square(z_fit)), np.mean(np.square(z_ignored))
    print(f"mean square normalised error: glitch fitted {ms_fit:.2f}, ignored {ms_ignored:.1f}")
    assert lo < ms_fit < hi
    assert ms_ignored > 10 * hi
