"""ELL1H with STIGMA: the companion mass H3 / (T_sun STIGMA^3) it implies is bounded by M2's
plausibility limit (100 Msun), refused at the STIGMA line just above it, read just below.

Truth: Freire & Wex 2010 eq. 20-22, H3 = T_sun M2 STIGMA^3 with T_sun = GM_sun / c^3 from
astropy.constants (IAU 2015 nominal GM_sun), and the documented M2 bound of
`ephemeris.par_keys.PLAUSIBLE` (100 Msun). The H3 of each case is formed here from M2 and
STIGMA, 1e-4 either side of the bound (far beyond any rounding of T_sun).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from astropy import constants

from ephemeris.par_keys import PLAUSIBLE, ParFileError
from ephemeris.parfile import ParFile
from ephemeris.timing_model import TimingModel

T_SUN_S = float((constants.GM_sun / constants.c ** 3).to_value("s"))
M2_BOUND_MSUN = PLAUSIBLE["M2"][1]
PROBE = (Path(__file__).parent / "data" / "par_probes" / "ell1h_stigma.par").read_text()


def _text(stigma, m2_msun):
    h3 = T_SUN_S * m2_msun * stigma ** 3
    lines = [ln for ln in PROBE.splitlines() if ln.split()[:1] not in (["H3"], ["STIGMA"])]
    return "\n".join(lines) + f"\nH3 {h3!r}\nSTIGMA {stigma!r}\n"


@pytest.mark.parametrize("stigma", [0.05, 0.3, 0.6, 0.9])
def test_an_implied_mass_just_below_the_bound_is_read(stigma):
    assert M2_BOUND_MSUN == 100.0
    model = TimingModel(ParFile.parse(_text(stigma, M2_BOUND_MSUN * (1 - 1e-4)), source="e.par"))
    assert model.binary.exact and model.binary.stigma == stigma


@pytest.mark.parametrize("stigma", [0.05, 0.3, 0.6, 0.9])
def test_an_implied_mass_just_above_the_bound_is_refused_at_stigma(stigma):
    text = _text(stigma, M2_BOUND_MSUN * (1 + 1e-4))
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(text, source="e.par"))
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.startswith("STIGMA "))
    assert (err.value.line, err.value.key) == (line, "STIGMA")
    assert "implies a companion mass H3 / (T_sun STIGMA^3) above 100 Msun" in str(err.value)
