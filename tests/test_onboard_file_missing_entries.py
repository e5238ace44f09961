"""An onboard ephemeris file without its required arrays is refused naming the file and them.

The file is written here with numpy (a valid .npz holding only `bodies` and `gm_m3s2`), so the
expectation is known: the path, and e.g. `format_version` and `digest` among the missing.
"""

import numpy as np
import pytest

from ephemeris.errors import DataError
from ephemeris.onboard import OnboardEphemeris


def test_missing_entries_are_named_with_the_file(tmp_path):
    path = tmp_path / "onboard_partial.npz"
    np.savez(path, bodies=np.array(["sun"]), gm_m3s2=np.array([1.327e20]))
    with pytest.raises(DataError) as err:
        OnboardEphemeris(path)
    msg = str(err.value)
    assert f"onboard ephemeris file {path}:" in msg
    assert "missing entries" in msg and "format_version" in msg and "digest" in msg
