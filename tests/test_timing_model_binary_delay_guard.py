"""A binary orbit that stops being an orbit inside the model's span is refused when the model is
built, naming the span, not left to give NaN phases in flight.

Truth: Kepler's equation has a bound-orbit solution only for e < 1; with EDOT = 1e-8 /s (above
TEMPO's 1e-7 threshold it would be read in 1e-12 units, so this is the raw rate) an ECC of 0.9
passes 1 some 0.1 / 1e-8 s = 116 days after T0, inside the probe's span (START 57500) and the
mission era (MJD 61041 .. 63232, `timing_model.MISSION_ERA_MJD`). The documented guard
(TimingModel._check_span): refuse a model whose binary delay is not finite anywhere there.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel

BT = (Path(__file__).parent / "data" / "par_probes" / "bt.par").read_text()


def _bt(ecc, edot):
    lines = [ln for ln in BT.splitlines() if ln.split()[:1] not in (["ECC"], ["EDOT"])]
    return "\n".join(lines) + f"\nECC {ecc}\nEDOT {edot}\n"


def test_an_orbit_whose_eccentricity_passes_one_is_refused_naming_the_span():
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(_bt(0.9, "1e-8"), source="b.par"))
    assert (err.value.line, err.value.key) == (None, None)
    assert str(err.value) == ("b.par: the model is unusable at MJD 57500..63232: the binary "
                              "delay is not finite; check the spin, glitch, WAVE and binary "
                              "fields")


def test_a_slow_eccentricity_change_is_read():
    # 1e-14 /s over the ~15 years to 2032 moves e by 5e-6: still an orbit
    model = TimingModel(ParFile.parse(_bt(0.9, "1e-14"), source="b.par"))
    assert model.binary is not None
