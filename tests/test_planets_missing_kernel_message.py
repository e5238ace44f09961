"""Without the skyfield-data package the DE421 error says how to install it, runnable as given.

The expectation is pip's command as a user types it ("pip install skyfield-data": the
distribution is named skyfield-data on PyPI), and the error class a user-caused missing
data file maps to (EphemerisDataMissing, a DataMissing), so the CLI prints one line.
"""

import sys

import pytest

from ephemeris.errors import DataMissing
from ephemeris.planets import EphemerisDataMissing, de421_path


def test_missing_package_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "skyfield_data", None)     # import now raises ImportError
    with pytest.raises(EphemerisDataMissing) as err:
        de421_path()
    assert isinstance(err.value, DataMissing)
    assert "pip install skyfield-data" in str(err.value)
    assert "de421.bsp" in str(err.value)
