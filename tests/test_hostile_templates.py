"""Gaussian template files (PINT's format) that used to trace back, hang or silently lose a peak.

Expectations: the real J0030 template (tests/data/real, written by PINT's tools) still reads to
the same density; each bad edit is refused in one line naming the file and the component.
"""

from pathlib import Path

import numpy as np
import pytest

from sim.formats import FormatError
from sim.formats.templates import read_gauss_template

REAL = Path(__file__).parent / "data" / "real" / "templateJ0030.3gauss"


def _edit(tmp_path, old, new):
    p = tmp_path / "t.gauss"
    text = REAL.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("value, match", [
    ("1.2.3", "is not a number"), ("e", "is not a number"), ("-", "is not a number"),
    ("1e999", "is not finite"),
])
def test_malformed_numbers_are_one_line_errors(tmp_path, value, match):
    with pytest.raises(FormatError, match=rf"t.gauss, line \d+: phas1 = .*{match}"):
        read_gauss_template(_edit(tmp_path, "phas1 = 0.17655", f"phas1 = {value}"))


def test_overflowing_amplitude_and_negative_density_are_refused(tmp_path):
    with pytest.raises(FormatError, match="not finite over the cycle"):
        read_gauss_template(_edit(tmp_path, "ampl1 = 0.28587", "ampl1 = 1e308"))
    # const = -0.5 makes the density negative off-pulse: it gave a smaller sigma, status ok
    with pytest.raises(FormatError, match="density is negative at phase"):
        read_gauss_template(_edit(tmp_path, "const = 0.00000", "const = -0.5"))


def test_a_peak_below_one_grid_bin_is_refused_not_dropped(tmp_path):
    with pytest.raises(FormatError, match="component 1's FWHM 1e-300 cycles is below one bin"):
        read_gauss_template(_edit(tmp_path, "fwhm1 = 0.05004", "fwhm1 = 1e-300"))


def test_a_phase_many_cycles_away_is_the_same_peak(tmp_path):
    # phas1 = 100.17655 is the same position on the cycle: the peak must not vanish
    ref = read_gauss_template(REAL).density(np.linspace(0, 1, 513))
    far = read_gauss_template(_edit(tmp_path, "phas1 = 0.17655", "phas1 = 100.17655"))
    assert np.allclose(far.density(np.linspace(0, 1, 513)), ref, rtol=1e-9, atol=1e-12)


def test_component_count_and_duplicates_are_bounded(tmp_path):
    p = tmp_path / "many.gauss"
    p.write_text("const = 0.1\n" + "".join(f"phas{k} = 0.5\nfwhm{k} = 0.05\nampl{k} = 0.01\n"
                                            for k in range(1, 102)))
    with pytest.raises(FormatError, match="more than 100 Gaussian components"):
        read_gauss_template(p)
    with pytest.raises(FormatError, match="phas1 given twice"):
        read_gauss_template(_edit(tmp_path, "phas1 = 0.17655", "phas1 = 0.17655\nphas1 = 0.3"))
