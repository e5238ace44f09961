"""ELL1 on a tight, wide and eccentric orbit, where the second derivative of the Roemer delay in
the orbital phase (its e^3 terms, Zhu et al. 2019) reaches the phase, against PINT.

Truth: PINT's ELL1 model (independent implementation), SSB phase to PINT_TOL_CYCLES (1e-5
cycles). With x = 20 lt-s, PB = 0.05 d (n = 2 pi / PB = 1.45e-3 /s) and EPS1 = EPS2 = 0.2, the
e^3 terms of d2(delay)/dPhi2 enter the delay as 0.5 n^2 x^2 e^3 ~ 1e-5 s, a few 1e-3 cycles at
F0 = 600 Hz: hundreds of times the tolerance. Both models stop at the same order (the e^4 terms
neither carries do not enter the comparison). The orbit is no real pulsar's: it is chosen to
make these terms visible.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("pint")

from benchmarks.fuzzing.par import model_phase, pint_compare  # noqa: E402
from sim.ground import par_pint  # noqa: E402

PROBE = (Path(__file__).parent / "data" / "par_probes" / "orbwave.par").read_text()


def test_tight_eccentric_ell1_times_as_pint():
    par_pint.setup_pint_offline()
    drop = (["PB"], ["A1"], ["EPS1"], ["EPS2"], ["F0"])
    lines = [ln for ln in PROBE.splitlines()
             if not ln.startswith("ORBWAVE") and ln.split()[:1] not in drop]
    text = "\n".join(lines) + "\nF0 600.0\nPB 0.05\nA1 20.0\nEPS1 0.2\nEPS2 0.2\n"
    k, f, _ = model_phase(text)
    verdict, why = pint_compare(text, k, f)
    assert verdict == "agree", why
