"""ELL1 at an eccentricity where its third-order terms (Zhu et al. 2019) matter, against PINT.

Truth: PINT's ELL1 model, fed the shipped J1012+5307 .par with EPS1, EPS2 raised to 0.02,
0.015 (e = 0.025): the terms of order x e^3 are ~300 ns there (x = 0.58 light-seconds), so a
wrong coefficient in them shows, while the e^4 terms both leave out are ~x e^4 = 0.2 ns. The
catalogue file's own e ~ 1e-6 hides every term beyond the first order.
PINT runs offline (sim.ground.par_pint.setup_pint_offline).
"""

from pathlib import Path

import pytest

from ephemeris.pulsars import get_pulsar

pytest.importorskip("pint")

from sim.ground import par_pint  # noqa: E402


def test_eccentric_ell1_matches_pint(tmp_path):
    src = Path(get_pulsar("J1012+5307").par.source).read_text(encoding="utf-8")
    lines = []
    for ln in src.splitlines():
        key = ln.split()[:1]
        lines.append("EPS1 0.02" if key == ["EPS1"] else "EPS2 0.015" if key == ["EPS2"] else ln)
    path = tmp_path / "J1012+5307_eccentric.par"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    res = par_pint.compare_ssb_phase(path, n=40)
    # 1 ns: five times the e^4 terms neither model carries, 1/300 of the e^3 terms
    assert res["max_phase_error_ns"] < 1.0, res
