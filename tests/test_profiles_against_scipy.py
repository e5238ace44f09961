"""Pulse-profile templates against scipy's von Mises distribution.

Truth: scipy.stats.vonmises, pdf(x, kappa) = exp(kappa cos x) / (2 pi I0(kappa)); a component of
centre mu and weight w contributes w 2 pi pdf(2 pi (phi - mu), kappa) per cycle (the template
integrates to 1 over a cycle), kappa = ln 2 / (1 - cos(pi FWHM)) (half maximum at FWHM / 2 from
the centre). The derivative is scipy's pdf differenced centrally; the Fisher information on the
phase (docs/physics.md section 5) is scipy.integrate.quad of n_s^2 f'^2 / (n_b + n_s f).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize
from scipy.stats import vonmises

from ephemeris.profiles import PulseProfile, VonMises

COMPONENTS = [VonMises(0.15, 0.04, 3.0), VonMises(0.62, 0.2, 1.0)]
CONSTANT = 0.5                                     # a share of 0.5 / 4.5 of the flux


def _kappa(fwhm):
    return math.log(2.0) / (1.0 - math.cos(math.pi * fwhm))


def _scipy_f(phi):
    total = sum(c.weight for c in COMPONENTS) + CONSTANT
    out = np.full(np.shape(phi), CONSTANT / total)
    for c in COMPONENTS:
        out += c.weight / total * 2 * np.pi * vonmises.pdf(2 * np.pi * (phi - c.centre),
                                                           _kappa(c.fwhm))
    return out


@pytest.fixture(scope="module")
def profile():
    return PulseProfile(COMPONENTS, CONSTANT, name="test")


PHASES = np.array([-1.3, -0.2, 0.0, 0.1499, 0.15, 0.3, 0.62, 0.9, 1.15, 7.77])


def test_values_are_scipys_von_mises_sum(profile):
    want = _scipy_f(PHASES)
    assert np.allclose(profile.evaluate(PHASES, exact=True), want, rtol=1e-12, atol=0)
    assert np.allclose(profile(PHASES), want, rtol=1e-5, atol=0)      # the 65536-bin table
    assert profile.constant == pytest.approx(CONSTANT / 4.5, rel=1e-15)
    assert [c.weight for c in profile.components] == pytest.approx([3.0 / 4.5, 1.0 / 4.5])


def test_the_template_integrates_to_one_over_a_cycle(profile):
    value, _ = integrate.quad(lambda p: float(profile.evaluate(p, exact=True)), 0.0, 1.0,
                              points=[0.15, 0.62], limit=200)
    assert value == pytest.approx(1.0, abs=1e-10)


def test_derivative_is_the_slope_of_scipys_sum(profile):
    h = 1e-6
    want = (_scipy_f(PHASES + h) - _scipy_f(PHASES - h)) / (2 * h)
    scale = np.max(np.abs(want))
    assert np.max(np.abs(profile.derivative(PHASES, exact=True) - want)) < 1e-6 * scale
    assert np.max(np.abs(profile.derivative(PHASES) - want)) < 1e-4 * scale


def test_peak_and_fwhm_are_where_scipys_sum_has_them(profile):
    peak = optimize.minimize_scalar(lambda p: -_scipy_f(np.array(p)), bounds=(0.1, 0.2),
                                    method="bounded", options={"xatol": 1e-9}).x
    assert profile.peak_phase == pytest.approx(peak, abs=2.0 / PulseProfile.TABLE_BINS)
    half = 0.5 * _scipy_f(np.array(peak))
    lo = optimize.brentq(lambda p: _scipy_f(np.array(p)) - half, peak - 0.1, peak)
    hi = optimize.brentq(lambda p: _scipy_f(np.array(p)) - half, peak, peak + 0.1)
    assert profile.fwhm() == pytest.approx(hi - lo, abs=2.0 / PulseProfile.TABLE_BINS)


@pytest.mark.parametrize("n_s, n_b", [(1e4, 1e5), (300.0, 0.0)])
def test_fisher_information_is_the_integral(profile, n_s, n_b):
    h = 1e-6

    def integrand(p):
        f = _scipy_f(np.array(p))
        d = (_scipy_f(np.array(p + h)) - _scipy_f(np.array(p - h))) / (2 * h)
        return float(n_s ** 2 * d ** 2 / (n_b + n_s * f))

    want, _ = integrate.quad(integrand, 0.0, 1.0, points=[0.15, 0.62], limit=400)
    assert profile.fisher_information(n_s, n_b) == pytest.approx(want, rel=1e-6)
