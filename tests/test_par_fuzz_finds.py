"""Par files the fuzz benchmark found read wrongly after the reader learned ORBWAVE and TCB
(2026-12-22), each refused in one line naming the line and the field.

Oracle: PINT read two of them and phased them thousands of cycles away from our reading (OM and
PBDOT of 1e20, where a float64 keeps nothing of the angle or the rate); the third (a non-numeric
ORBWAVE_EPOCH) raised a ValueError traceback. The limits are the population's with margin
(`ephemeris.par_keys.PLAUSIBLE`), not PINT's precision: a real OM (0-360 deg) or PBDOT
(<= 1e-10 s/s) is far inside them, which the last test checks on the probes' own values.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel

PROBES = Path(__file__).parent / "data" / "par_probes"


def _edit(name: str, key: str, value: str) -> str:
    lines = (PROBES / name).read_text().splitlines()
    out, hit = [], False
    for line in lines:
        if line.split() and line.split()[0] == key:
            out.append(f"{key} {value}")
            hit = True
        else:
            out.append(line)
    assert hit, f"{key} not in {name}"
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("name, key, value", [
    ("orbwave.par", "ORBWAVE_EPOCH", "0x10"),
    ("orbwave.par", "ORBWAVE_EPOCH", "--1"),
    ("tempo_units.par", "OM", "99999999999999999999"),
    ("tcb_units.par", "PBDOT", "99999999999999999999"),
])
def test_fuzz_finds_are_refused_at_their_line(name, key, value):
    text = _edit(name, key, value)
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(text, source=name))
    assert key in str(err.value) and name in str(err.value)


@pytest.mark.parametrize("name", ["orbwave.par", "tempo_units.par", "tcb_units.par"])
def test_the_probes_themselves_still_load(name):
    TimingModel(ParFile.parse((PROBES / name).read_text(), source=name))
