"""Secular orbit terms, BT's and DD's EDOT and A1DOT and ELL1's EPS1DOT/EPS2DOT, against PINT.

Truth: PINT's BT, DD and ELL1 binary models (independent implementation): SSB phase at the
fuzz benchmark's barycentric epochs, agreeing to PINT_TOL_CYCLES (1e-5 cycles). Each term is
first shown to move the phase by over 100 times that tolerance, so the agreement cannot come
from the term being left out.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pint")

from benchmarks.fuzzing.par import PINT_TOL_CYCLES, model_phase, pint_compare  # noqa: E402
from sim.ground import par_pint  # noqa: E402

PROBES = Path(__file__).parent / "data" / "par_probes"
BT = (PROBES / "bt.par").read_text()
DD = (PROBES / "fb_orbit_dd.par").read_text().replace(
    "FB0            1.1574074074074e-05\nFB1            -2.0e-20       # feature\n", "PB 1.0\n")
ELL1_EPSDOT = (PROBES / "ell1_epsdot.par").read_text()


@pytest.fixture(scope="module", autouse=True)
def _pint():
    par_pint.setup_pint_offline()


@pytest.mark.parametrize("base, with_term", [
    (BT, BT + "EDOT 2e-14\n"),
    (BT, BT + "A1DOT 1e-12\n"),
    (DD, DD + "EDOT 2e-14\n"),
    (par_pint.without_feature(ELL1_EPSDOT), ELL1_EPSDOT),      # EPS1DOT, EPS2DOT
], ids=["BT-EDOT", "BT-A1DOT", "DD-EDOT", "ELL1-EPSDOT"])
def test_secular_term_times_as_pint_times_it(base, with_term):
    assert base != with_term and "PB 1.0" in DD
    k0, f0, _ = model_phase(base)
    k, f, _ = model_phase(with_term)
    assert np.max(np.abs((k - k0).astype(np.float64) + (f - f0))) > 100 * PINT_TOL_CYCLES
    verdict, why = pint_compare(with_term, k, f)
    assert verdict == "agree", why
