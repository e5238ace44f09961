"""Hostile inputs: `xnav toa --events` with no --template at --harmonics 64 overfitted the
profile it folds from the data (the review: on the real NICER file of J0218+4232, 3361 photons,
the stated TOA sigma was 2.29 us against 21.7 us at 8 harmonics: every harmonic of noise
sharpens the template, and the Fisher sigma against it shrinks).

Now the harmonics are at most as many as the H-test's best m says the photons support (de
Jager, Raubenheimer & Swanepoel 1989), and the output says the template comes from the same
photons. Truth for the sigma: photons drawn with numpy's von Mises sampler from a known pulse
(plus a uniform background), and the Fisher bound of that true profile, 1/sqrt(N I) with
I = int (alpha g')^2 / ((1 - alpha) + alpha g) dphase integrated by scipy.integrate.quad (the
pulse is symmetric, so the phase and the pulsed fraction do not correlate and this is the
marginal bound the estimator states).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import integrate, special

from flightnav.toa import ToaEstimator
from sim.cli import main
from sim.formats.templates import profile_from_phases
from cli_errors import J0218_PAR, NICER


KAPPA, ALPHA, N = 12.0, 0.25, 3400       # a 0.1-turn pulse, 25 % pulsed, NICER-like counts


def _true_fisher_sigma_cycles() -> float:
    def g(x):                             # von Mises pulse, mean 1 over a turn
        return np.exp(KAPPA * (np.cos(2 * np.pi * x) - 1)) / special.i0e(KAPPA)

    def gp(x):
        return -g(x) * KAPPA * 2 * np.pi * np.sin(2 * np.pi * x)

    info = integrate.quad(lambda x: (ALPHA * gp(x)) ** 2 / ((1 - ALPHA) + ALPHA * g(x)),
                          -0.5, 0.5, limit=200)[0]
    return 1.0 / np.sqrt(N * info)


def _stated_sigma_cycles(phases, select) -> float:
    tmpl = profile_from_phases(phases, None, 64, select=select)
    res = ToaEstimator(tmpl.pulse_template(), max_events=N).estimate_phases(phases)
    return res.sigma_theta_cycles


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_self_template_sigma_agrees_with_the_true_profiles_fisher_bound(seed):
    rng = np.random.default_rng(seed)
    n_pulsed = rng.binomial(N, ALPHA)
    phases = np.concatenate([rng.vonmises(0.0, KAPPA, n_pulsed) / (2 * np.pi),
                             rng.random(N - n_pulsed)]) % 1.0
    truth = _true_fisher_sigma_cycles()
    ratio = _stated_sigma_cycles(phases, select=True) / truth
    ratio_all_64 = _stated_sigma_cycles(phases, select=False) / truth
    print(f"seed {seed}: stated / true Fisher sigma {ratio:.2f} (all 64 harmonics: "
          f"{ratio_all_64:.2f})")
    # measured 1.23-1.38 (the Hann taper widens the template a little: conservative); the 64
    # harmonics the flag asked for state 0.42-0.49 of the truth, which this bound refuses
    assert 0.8 < ratio < 2.0
    assert ratio_all_64 < 0.6


def test_the_real_file_at_64_harmonics_states_what_the_data_support(capsys):
    out = {}
    for h in ("8", "64"):
        assert main(["toa", "--events", str(NICER), "--par", str(J0218_PAR), "--harmonics", h,
                     "--json"]) == 0
        out[h] = json.loads(capsys.readouterr().out)
    t64 = out["64"]["template"]
    assert t64["n_harmonics_asked"] == 64 and t64["from_same_photons"] is True
    # the H-test's best m on these photons is 7; its H is the pipeline's own (flight) H-test
    assert t64["n_harmonics"] == out["8"]["template"]["n_harmonics"] <= 8
    assert t64["h_test"] == pytest.approx(out["64"]["toas"][0]["h_test"], rel=1e-6)
    # 2.29 us before; now the same sigma whatever the flag allows (21.7 us at 8 before)
    assert out["64"]["toas"][0]["sigma_us"] == out["8"]["toas"][0]["sigma_us"] > 15.0
    assert main(["toa", "--events", str(NICER), "--par", str(J0218_PAR), "--harmonics",
                 "64"]) == 0
    assert "folded from these same photons" in capsys.readouterr().out
