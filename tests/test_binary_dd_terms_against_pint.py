"""DD's aberration (A0, B0) and deformation (DR, DTH) terms, and ELL1H with H3 = 0, against PINT.

Truth: PINT's DD and ELL1H binary models (independent implementation), SSB phase at the fuzz
benchmark's barycentric epochs, agreeing to PINT_TOL_CYCLES (1e-5 cycles; 50 ns at 200 Hz).
Each term is first shown to move the phase by far more than that tolerance, so an agreement
is no accident of a term left out.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pint")

from benchmarks.fuzzing.par import PINT_TOL_CYCLES, model_phase, pint_compare  # noqa: E402
from sim.ground import par_pint  # noqa: E402

PROBES = Path(__file__).parent / "data" / "par_probes"
# the probe's DD orbit with the period given as PB (FB0 = 1 / 86400 s is 1 day)
DD = (PROBES / "fb_orbit_dd.par").read_text().replace(
    "FB0            1.1574074074074e-05\nFB1            -2.0e-20       # feature\n", "PB 1.0\n")


@pytest.fixture(scope="module", autouse=True)
def _pint():
    par_pint.setup_pint_offline()


@pytest.mark.parametrize("terms", ["A0 5e-6\nB0 -3e-6\n", "A0 4e-6\n", "B0 4e-6\n",
                                   "DR 1e-3\nDTH 2e-3\n", "DR 1e-3\n", "DTH 2e-3\n"])
def test_dd_terms_time_as_pint_times_them(terms):
    assert "PB 1.0" in DD
    k0, f0, _ = model_phase(DD)
    k, f, _ = model_phase(DD + terms)
    moved = np.max(np.abs((k - k0).astype(np.float64) + (f - f0)))
    assert moved > 30 * PINT_TOL_CYCLES
    verdict, why = pint_compare(DD + terms, k, f)
    assert verdict == "agree", why


def test_ell1h_with_no_shapiro_amplitude_times_as_pint():
    text = (PROBES / "ell1h_stigma.par").read_text().replace("H3             2.0e-6", "H3 0.0")
    assert "H3 0.0" in text
    k, f, _ = model_phase(text)
    verdict, why = pint_compare(text, k, f)
    assert verdict == "agree", why
