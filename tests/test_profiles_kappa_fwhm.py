"""The von Mises component's width <-> concentration conversion, from its definition.

A component exp(kappa (cos x - 1)), x = 2 pi (phase - centre), is at half its peak where
cos x = 1 - ln 2 / kappa: its full width at half maximum is x_half / pi cycles. The oracle is
that defining equation solved numerically by scipy's brentq (not the closed form under test),
and, for kappa <= ln 2 / 2, the fact that the component never falls to half its peak
(cos x >= -1 > 1 - ln 2 / kappa), so that its width is the whole cycle.
"""

import math

import pytest
from scipy.optimize import brentq

from ephemeris.profiles import VonMises, kappa_to_fwhm


def _half_maximum_fwhm(kappa):
    # x in (0, pi] with exp(kappa (cos x - 1)) = 1/2; the FWHM is 2 x / (2 pi) cycles
    x = brentq(lambda x: math.exp(kappa * (math.cos(x) - 1.0)) - 0.5, 1e-12, math.pi,
               xtol=1e-15, rtol=1e-15)
    return x / math.pi


@pytest.mark.parametrize("kappa", [0.35, 0.5, 1.0, 3.0, 30.0, 3e3])
def test_fwhm_of_a_concentration_is_its_half_maximum(kappa):
    # 1e-12: brentq's xtol/rtol (1e-15) through acos near its steep ends
    assert kappa_to_fwhm(kappa) == pytest.approx(_half_maximum_fwhm(kappa), rel=1e-12, abs=0.0)


@pytest.mark.parametrize("kappa", [0.1, 0.3, math.log(2.0) / 2.0])
def test_a_component_wider_than_the_cycle_has_fwhm_one(kappa):
    # at kappa = ln 2 / 2 the half maximum is reached exactly at x = pi (fwhm 1)
    assert kappa_to_fwhm(kappa) == 1.0


@pytest.mark.parametrize("fwhm", [0.003, 0.05, 0.3, 0.7])
def test_round_trip_through_the_component_kappa(fwhm):
    kappa = VonMises(centre=0.0, fwhm=fwhm, weight=1.0).kappa
    assert kappa_to_fwhm(kappa) == pytest.approx(fwhm, rel=1e-12, abs=0.0)
