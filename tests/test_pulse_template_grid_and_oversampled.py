"""The template's table grid, and a template given more samples than its table holds.

Truth: a band-limited profile f(p) = 1 + 0.5 cos(2 pi (p - 0.3)) + 0.2 sin(4 pi p), whose
FFT interpolation is exact, so the tables must equal f and f' in closed form at their own
phases k / m to rounding, whether the samples number the table size (4096) or twice it (8192:
the extra harmonics are empty). Tolerances: f to 1e-12 (a few ulps of values of order 1
after two 4096-point FFTs); f' to 1e-11, since the derivative multiplies each harmonic's
rounding by 2 pi k, k up to 2048 (measured 3e-12).
"""

import numpy as np
import pytest

from flightnav.pulse_template import PulseTemplate


def _f(p):
    return 1.0 + 0.5 * np.cos(2 * np.pi * (p - 0.3)) + 0.2 * np.sin(4 * np.pi * p)


def _df(p):
    return -np.pi * np.sin(2 * np.pi * (p - 0.3)) + 0.8 * np.pi * np.cos(4 * np.pi * p)


@pytest.mark.parametrize("n_samples", [4096, 8192])
def test_grid_is_the_table_at_k_over_m(n_samples):
    tpl = PulseTemplate(_f(np.arange(n_samples) / n_samples), n_table=4096)
    phases, f, df = tpl.grid()
    np.testing.assert_array_equal(phases, np.arange(4096) / 4096)
    np.testing.assert_allclose(f, _f(phases), rtol=0, atol=1e-12)
    np.testing.assert_allclose(df, _df(phases), rtol=0, atol=1e-11)
