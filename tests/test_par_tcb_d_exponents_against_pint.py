"""A UNITS TCB file written in TEMPO's D notation converts to TDB as PINT converts it, values and
uncertainties.

Truth: PINT 1.1.8's reader (`get_model(..., allow_tcb=True)`, which reads Fortran D exponents
and applies `convert_tcb_tdb` to values and uncertainties), on the same text: our converted
entry against PINT's parameter value and uncertainty_value, to 1e-15 relative (PINT holds some
in float64). The D-notation fields cover each kind of conversion: a frequency (F0, PX, GLF0_1:
K^1), F1 (K^2), a time (PB, A1: K^-1) and an epoch (T0: (t - MJD0) / K + MJD0, its uncertainty
/ K); both 'D' and 'd' are written.
"""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import pytest

pytest.importorskip("pint")

from ephemeris.parfile import ParFile  # noqa: E402
from sim.ground import par_pint  # noqa: E402

PROBE = Path(__file__).parent / "data" / "par_probes" / "tcb_units.par"
IN_D_NOTATION = {
    "F0             218.8118439157": "F0 218.8118439157 1 1.0D-11",
    "F1             -2.1e-15": "F1 -2.1D-15 1 3.0D-20",
    "PB             2.0291": "PB 2.0291 1 2.0D-7",
    "A1             11.0": "A1 1.1D1 1 1.0d-6",
    "T0             57999.3": "T0 57999.3 1 1.0D-5",
    "GLF0_1         1.0e-7": "GLF0_1 1.0d-7 1 2.0D-9",
    "PX             2.0": "PX 2.0D0 1 0.1D0",
}


@pytest.fixture(scope="module")
def both():
    par_pint.setup_pint_offline()
    text = PROBE.read_text()
    for written, d_form in IN_D_NOTATION.items():
        assert written in text
        text = text.replace(written, d_form)
    return ParFile.parse(text, source="tcb.par"), par_pint.pint_model(text)


def _close(ours: str, theirs) -> bool:
    a, b = Decimal(ours), Decimal(repr(float(theirs))) if isinstance(theirs, float) else \
        Decimal(str(theirs))
    return abs(a - b) <= Decimal("1e-15") * abs(b)


@pytest.mark.parametrize("key", ["F0", "F1", "PB", "A1", "T0", "GLF0_1", "PX"])
def test_value_and_uncertainty_are_pints(both, key):
    ours, pint_model = both
    entry, param = ours.entry(key), getattr(pint_model, key)
    assert _close(entry.value, param.value), (entry.value, param.value)
    assert _close(entry.uncertainty, param.uncertainty_value), (entry.uncertainty,
                                                                param.uncertainty_value)
    assert ours["UNITS"] == "TDB"
