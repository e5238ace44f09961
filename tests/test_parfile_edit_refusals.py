"""Editing a .par file in memory refuses what reading it would refuse, naming file and field.
Truth: the reader's own classification of keys (ephemeris.par_keys: OM2DOT, the second
derivative of OM, is not modelled and so refused)."""

import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.pulsars import get_pulsar


def test_setting_a_refused_par_key_names_the_file_and_the_key():
    """ParFile.set of a key the reader refuses (OM2DOT: not modelled) raises the same error as
    reading it would: file and field named."""
    par = get_pulsar("J0437-4715").par.copy()
    with pytest.raises(ParFileError) as err:
        par.set("OM2DOT", 70.0)
    assert err.value.key == "OM2DOT" and err.value.source == par.source
    assert "not supported" in str(err.value) and par.source in str(err.value)
