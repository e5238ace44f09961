"""ELL1H: a non-zero H4 with H3 = 0 is refused naming the file, the H4 line and the field.

In Freire & Wex's orthometric parametrisation H4 = H3 * STIGMA, so H4 != 0 with H3 = 0 has no
orbit behind it. The probe tests/data/par_probes/ell1h_h3.par is edited here (H3 0, H4 1e-6).
"""

from pathlib import Path

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile
from ephemeris.timing_model import TimingModel

PROBE = Path(__file__).parent / "data" / "par_probes" / "ell1h_h3.par"


def test_h4_without_h3_is_refused_at_its_line():
    lines = [("H3 0.0" if ln.split()[:1] == ["H3"] else ln)
             for ln in PROBE.read_text(encoding="utf-8").splitlines()] + ["H4 1e-6"]
    par = ParFile.parse("\n".join(lines) + "\n", "ell1h_h4.par")
    with pytest.raises(ParFileError) as err:
        TimingModel(par)
    assert (err.value.source, err.value.line, err.value.key) == ("ell1h_h4.par", len(lines), "H4")
    assert str(err.value).startswith(f"ell1h_h4.par, line {len(lines)}: field H4: ")
