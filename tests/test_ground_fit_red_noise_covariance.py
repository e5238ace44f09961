"""The ground fit's red-noise covariance C_red against a Monte Carlo of random-walk FM.

Truth: random-walk frequency modulation is the integrated Wiener process: the fractional
frequency y is a Brownian motion of density q (s^2/s^3 on the time offset), the time offset
delta_t its integral. It is drawn here exactly at the TOA epochs (the standard exact
discretisation of the integrated Wiener process: covariance q [[h^3/3, h^2/2], [h^2/2, h]] over
a step h), started 30 days before the first TOA, and fitted by numpy least squares with the
design (1, dt, dt^2/2), dt = t - t_fit. The fitted parameters' error against the process's own
time offset and frequency at the fit epoch (and 0 for F1), in cycles, Hz and Hz/s, has the
covariance the upload must add: `fit_upload(known_q=q)` minus the white-noise fit's covariance.
The existing check (`tests/test_ground_fit_uploads.py`) tests this through a 60-seed chi-square,
whose 99% interval (0.6..1.5 times its expectation) cannot see a C_red off by tens of percent;
this one holds it to 5%.
"""

import numpy as np

from ephemeris.constants import DAY_S
from ephemeris.pulsars import get_pulsar
from ephemeris.timescales import utc_to_mission
from sim.ground import timing_fit as gs

FIT = utc_to_mission("2027-01-01T00:00:00")
Q = 1e-28                      # s^2/s^3; the C_red part scales with q exactly
N_DRAWS = 20_000


def _toa_offsets_s():
    timing = gs.GROUND_TIMING["B1821-24"]
    n = int(np.floor(timing.span_days / timing.cadence_days)) + 1
    return -np.arange(n)[::-1] * timing.cadence_days * DAY_S, timing.toa_sigma_s


def _monte_carlo_covariance(dt, f0, rng):
    """Covariance (cycles, Hz, Hz/s) of the least-squares fit's error under RW FM of density Q."""
    t = np.concatenate([[dt[0] - 30 * DAY_S], dt])
    h = np.diff(t)
    offset = np.zeros(N_DRAWS)
    freq = np.zeros(N_DRAWS)
    at_toas = np.empty((N_DRAWS, dt.size))
    for k, step in enumerate(h):
        cov = Q * np.array([[step ** 3 / 3, step ** 2 / 2], [step ** 2 / 2, step]])
        w = rng.standard_normal((N_DRAWS, 2)) @ np.linalg.cholesky(cov).T
        offset = offset + freq * step + w[:, 0]
        freq = freq + w[:, 1]
        at_toas[:, k] = offset
    # columns scaled to the span: unscaled, dt^2 / 2 ~ 1e15 s^2 puts the smallest singular
    # value under lstsq's default cut-off and the fit silently drops a column
    span = -dt[0]
    scale = np.array([1.0, 1.0 / span, 1.0 / span ** 2])
    design = np.stack([np.ones_like(dt), dt, 0.5 * dt * dt], axis=1) * scale
    fitted, *_ = np.linalg.lstsq(design, at_toas.T, rcond=None)          # (3, N_DRAWS)
    fitted = fitted * scale[:, None]                                       # s, s/s, 1/s
    truth = np.stack([offset, freq, np.zeros(N_DRAWS)])
    err_cycles = f0 * (fitted - truth)
    return np.cov(err_cycles)


def test_red_noise_covariance_matches_monte_carlo():
    psr = get_pulsar("B1821-24")
    offsets, sigma = _toa_offsets_s()
    toas = FIT + offsets
    red = gs.fit_upload(psr, toas, sigma, 2.0, red_noise=True, known_q=Q)
    white = gs.fit_upload(psr, toas, sigma, 2.0, red_noise=False)
    assert red.red_noise_q == Q
    c_red = red.covariance - white.covariance
    mc = _monte_carlo_covariance(offsets, float(psr.f0_hz), np.random.default_rng(11))
    # 20 000 draws: a variance's relative 1 sigma is sqrt(2 / 20 000) = 1%; 5% is 5 sigma
    np.testing.assert_allclose(np.diag(c_red), np.diag(mc), rtol=0.05, atol=0.0)
    # correlations: 1 sigma (1 - rho^2) / sqrt(N) < 0.007; 0.035 is 5 sigma
    corr = c_red / np.sqrt(np.outer(np.diag(c_red), np.diag(c_red)))
    corr_mc = mc / np.sqrt(np.outer(np.diag(mc), np.diag(mc)))
    np.testing.assert_allclose(corr, corr_mc, rtol=0.0, atol=0.035)
    # the red part is not negligible next to the white fit here (else the check would be idle)
    assert np.all(np.diag(c_red) > 0.1 * np.diag(white.covariance))


def _on_pulses(model, toas):
    """The pulse arrivals of `model` nearest `toas` (Newton on its phase, as the ground's
    simulate_toas does on the truth's)."""
    for _ in range(2):
        _, frac = model.phase(toas)
        toas = toas + (-np.asarray(frac) / float(model.frequency_hz(toas)[0]))
    return toas


def test_red_noise_density_is_the_method_of_moments_estimate():
    """TOAs = the model's pulses + RW FM of density q (drawn as above) + white noise of the
    stated 1 us: the fit's method-of-moments q averages to the q drawn. Truth: the moment
    identity E[chi2] = dof + q tr(Rp K Rp') / sigma^2 holds for the process drawn here (exact
    discretisation, not the code's K1). The red part's expected chi-square is ~74 against the
    dof's 24, so an estimate that forgot to take the dof off would read ~1.3, and max(0, .)
    rarely clips; 300 fits give a mean with a few % 1 sigma, bound 10%."""
    psr = get_pulsar("B1821-24")
    offsets, sigma = _toa_offsets_s()
    base = _on_pulses(psr.timing_model, FIT + offsets)
    q_drawn = 2e-31          # 400 days: sqrt(q t^3 / 3) ~ 0.05 ms = 0.02 cycles, no wrapping
    rng = np.random.default_rng(5)
    t = np.concatenate([[offsets[0] - 30 * DAY_S], offsets])
    qs = []
    for _ in range(300):
        off, fr = 0.0, 0.0
        x = np.empty(offsets.size)
        for k, step in enumerate(np.diff(t)):
            cov = q_drawn * np.array([[step ** 3 / 3, step ** 2 / 2], [step ** 2 / 2, step]])
            w = np.linalg.cholesky(cov) @ rng.standard_normal(2)
            off, fr = off + fr * step + w[0], fr + w[1]
            x[k] = off
        up = gs.fit_upload(psr, base + (x + sigma * rng.standard_normal(x.size)), sigma, 2.0,
                           red_noise=True)
        qs.append(up.red_noise_q)
    ratio = float(np.mean(qs)) / q_drawn
    print(f"mean q / q drawn {ratio:.3f}")
    assert abs(ratio - 1.0) < 0.10, ratio
    # white noise alone: chi2 ~ dof, q = 0 in about half the fits; 3 sigma of chi2(24) above
    # its dof (21) is 0.28 q_drawn
    up_white = gs.fit_upload(psr, base + sigma * rng.standard_normal(offsets.size), sigma, 2.0,
                             red_noise=True)
    print(f"white only: q / q drawn {up_white.red_noise_q / q_drawn:.4f}, chi2/dof {up_white.reduced_chi2:.2f}")
    assert up_white.red_noise_q < 0.3 * q_drawn
