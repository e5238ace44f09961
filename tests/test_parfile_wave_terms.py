"""WAVE terms (Tempo2's harmonic whitening) need both WAVE_OM and WAVE1: the missing one is
named, with the key that asked for it. Truth: Tempo2's definition of the WAVE model (the
frequency WAVE_OM and at least one harmonic pair WAVE1)."""

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.parfile import ParFile
from ephemeris.pulsars import get_pulsar


def test_wave_om_without_wave1_is_refused_naming_both():
    text = open(get_pulsar("J0437-4715").par.source, encoding="utf-8").read() + "WAVE_OM 0.01\n"
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text, source="edited.par")
    assert err.value.key == "WAVE1"
    assert "WAVE_OM given but no WAVE1" in str(err.value) and "edited.par" in str(err.value)
