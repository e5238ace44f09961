"""PulseTemplate's tables, lookups, integral, bin means, harmonics and Fisher information for a
band-limited template whose every quantity has a closed form.

Truth: f(p) = 1 + A cos(2 pi p) + B sin(4 pi p) (mean 1: the normalisation leaves it as it is,
whatever scale the samples are given in), so

    f'(p)  = -2 pi A sin(2 pi p) + 4 pi B cos(4 pi p)
    f''(p) = -4 pi^2 A cos(2 pi p) - 16 pi^2 B sin(4 pi p)
    int_0^p f = p + A sin(2 pi p) / (2 pi) + B (1 - cos(4 pi p)) / (4 pi)
    harmonics (f = 1 + 2 Re sum_k c_k e^{2 pi i k p}): c_1 = A / 2, c_2 = -i B / 2, others 0

and the Fisher information is the integral of its docstring, done by scipy's quad. The lookups
interpolate linearly between table points k/m, so between them the error is at most
max|g''| / (8 m^2) for each tabulated g (f, f', f''): that is the tolerance used there (plus
rounding), and for the bin means (differences of the integral of the interpolant of f, each
within max|f''| / (8 m^2) of the true integral: a whole period of it is exact); at the table
points the FFT interpolation is exact to rounding. The off-diagonal Fisher term vanishes for
every template (f' h(f) is a derivative, periodic), so only its value 0 is checked by quad.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from flightnav.pulse_template import PulseTemplate

A, B = 0.6, 0.25
TWO_PI = 2.0 * np.pi


def f(p):
    return 1.0 + A * np.cos(TWO_PI * p) + B * np.sin(2 * TWO_PI * p)


def df(p):
    return -TWO_PI * A * np.sin(TWO_PI * p) + 2 * TWO_PI * B * np.cos(2 * TWO_PI * p)


def d2f(p):
    return -TWO_PI ** 2 * A * np.cos(TWO_PI * p) - 4 * TWO_PI ** 2 * B * np.sin(2 * TWO_PI * p)


def integral(p):
    return p + A * np.sin(TWO_PI * p) / TWO_PI + B * (1 - np.cos(2 * TWO_PI * p)) / (2 * TWO_PI)


def _bound(max_second, m):
    return max_second / (8.0 * m * m) + 1e-9


@pytest.mark.parametrize("n, m, offset", [(64, 256, 0.0), (256, 128, 0.0), (64, 512, 0.5)])
def test_lookups_integral_and_bin_means_follow_the_closed_form(n, m, offset):
    k = np.arange(n)
    tpl = PulseTemplate(7.5 * f((k + offset) / n), n_table=m, sample_offset=offset)
    assert tpl.n_table == m
    rng = np.random.default_rng(n + m)
    p = np.concatenate([rng.uniform(-2.0, 3.0, 500), [0.0, 1.0, 0.999999, -0.25, 1.5]])
    g2 = (TWO_PI ** 2) * (A + 4 * B)                       # bounds of |f''|, |f'''|, |f''''|
    g3 = (TWO_PI ** 3) * (A + 8 * B)
    g4 = (TWO_PI ** 4) * (A + 16 * B)
    assert np.max(np.abs(tpl.evaluate(p) - f(p))) <= _bound(g2, m)
    assert np.max(np.abs(tpl.derivative(p) - df(p))) <= _bound(g3, m) + 1e-8
    assert np.max(np.abs(tpl.second_derivative(p) - d2f(p))) <= _bound(g4, m) + 1e-6
    # table points: exact to rounding
    q = np.arange(m) / m
    assert np.max(np.abs(tpl.evaluate(q) - f(q))) < 1e-12
    assert np.max(np.abs(tpl.second_derivative(q) - d2f(q))) < 1e-9
    # the integral is that of the interpolant `evaluate` uses, exactly: the piecewise-linear
    # L through (k/m, f(k/m)), integrated here by np.trapezoid over its kinks (exact for a
    # piecewise-linear function); a whole period of L integrates to 1 (the trapezoid rule is
    # exact for a trigonometric polynomial of degree < m)
    nodes = np.arange(m + 1) / m
    for x in p[:60].tolist() + [0.0, 1.0, -0.25, 2.75]:
        whole = np.floor(x)
        u = x - whole
        xs = np.append(nodes[nodes < u], u)
        want = whole + np.trapezoid(np.interp(xs, nodes, f(nodes)), xs)
        assert abs(tpl.integral(np.array([x]))[0] - want) < 1e-12 * (1 + abs(x)), x
    # bin means of f(p - theta): (int over the bin) * n_bins
    theta, nb = 0.137, 10
    edges = np.arange(nb + 1) / nb - theta
    want = nb * np.diff(integral(edges))
    assert np.max(np.abs(tpl.bin_means(theta, nb) - want)) <= nb * 2 * g2 / (8 * m * m) + 1e-10
    # harmonics: c_1 = A/2, c_2 = -i B/2, the rest 0, as many as the table and samples hold
    h = tpl.harmonics
    assert h.shape == (min(n // 2 + 1, m // 2 + 1) - 1,)
    assert abs(h[0] - A / 2) < 1e-12 and abs(h[1] - (-0.5j * B)) < 1e-12
    assert np.max(np.abs(h[2:])) < 1e-12
    assert tpl.f_min == pytest.approx(np.min(f(q)), abs=1e-12)


def test_fisher_information_is_the_integral_of_its_docstring():
    tpl = PulseTemplate(f(np.arange(1024) / 1024), n_table=1024)
    for n_counts, a in ((1000.0, 0.3), (2.5e4, 0.9), (10.0, 0.0)):
        def g(p):
            return (1 - a) + a * f(p)
        want = n_counts * np.array([
            [quad(lambda p: (a * df(p)) ** 2 / g(p), 0, 1)[0],
             quad(lambda p: -(a * df(p)) * (f(p) - 1) / g(p), 0, 1)[0]],
            [quad(lambda p: -(a * df(p)) * (f(p) - 1) / g(p), 0, 1)[0],
             quad(lambda p: (f(p) - 1) ** 2 / g(p), 0, 1)[0]]])
        got = tpl.fisher_cycles2(n_counts, a)
        assert got.shape == (2, 2) and got[0, 1] == got[1, 0]
        assert np.allclose(got, want, rtol=1e-10, atol=1e-9 * n_counts)
    # a = 0: no information on the phase, (f - 1)^2 integrates to (A^2 + B^2) / 2
    assert tpl.fisher_cycles2(10.0, 0.0)[1, 1] == pytest.approx(10 * (A * A + B * B) / 2, rel=1e-12)


def test_a_sharp_template_is_kept_positive_with_mean_one_and_bad_samples_are_refused():
    s = np.zeros(64)
    s[10] = 1.0                                  # a one-sample spike: its FFT rings below 0
    tpl = PulseTemplate(s, n_table=256)
    q = np.arange(256) / 256
    v = tpl.evaluate(q)
    # clipped at 1e-6 and renormalised: positive everywhere (the likelihood needs f > 0), the
    # clipped points all at the same least value, f_min
    assert np.min(v) > 0 and tpl.f_min == pytest.approx(np.min(v), rel=1e-12)
    assert np.sum(np.isclose(v, np.min(v), rtol=1e-9)) > 10
    assert np.mean(v) == pytest.approx(1.0, abs=1e-12)
    assert np.argmax(v) == 40                    # sample 10 of 64 is phase 10/64 = 40/256
    for bad in (np.ones(7), np.ones((8, 2)), np.r_[np.ones(8), np.nan], -np.ones(8),
                np.zeros(8), np.r_[np.ones(8), np.inf]):
        with pytest.raises(ValueError, match="need >= 8 finite samples with a positive mean"):
            PulseTemplate(bad)
    assert PulseTemplate(np.ones(8)).f_min == pytest.approx(1.0)   # 8 samples suffice
