"""ELL1H gives the Shapiro delay by H3 (with H4 or STIGMA): M2 or SINI beside it is refused.

Freire & Wex (2010, MNRAS 409, 199): the orthometric parameters replace (M2, SINI); a file
giving both describes the Shapiro delay twice, so the reader refuses the extra field naming its
line. The probe file is tests/data/par_probes/ell1h_h3.par (accepted as it is).
"""

from pathlib import Path

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile

PROBE = Path(__file__).parent / "data" / "par_probes" / "ell1h_h3.par"


def test_the_probe_is_accepted():
    ParFile.parse(PROBE.read_text(encoding="utf-8"), "ell1h.par").validate()


@pytest.mark.parametrize("extra", ["M2 0.2", "SINI 0.99"])
def test_m2_or_sini_with_ell1h_is_refused_at_its_line(extra):
    lines = PROBE.read_text(encoding="utf-8").splitlines() + [extra]
    with pytest.raises(ParFileError) as err:
        ParFile.parse("\n".join(lines) + "\n", "ell1h.par").validate()
    assert err.value.key == extra.split()[0] and err.value.line == len(lines)
    assert "not allowed with ELL1H" in str(err.value)
