"""Dynamics' constructor guards, each bad argument alone, beside accepted bounds.

Reference: the class docstring ("``"sun"`` must be in it whenever SRP or relativity is on";
bodies a subset of ``ephemeris.bodies``), gm_m3s2 aligned with the bodies, and the physics of
the SRP parameters (an area-to-mass ratio is finite and >= 0, Cr finite). The ephemeris is a
stand-in with the two attributes the constructor reads; the body GMs are the IAU values of the
Sun and Mars (only their layout matters here). Zero bodies outside `bodies` get GM 0 (the
constructor's comment), checked on the accepted case.
"""

import math
import types

import numpy as np
import pytest

from flightnav.dynamics import Dynamics

GM = [1.32712440018e20, 4.282837e13]


def _eph(gm=GM):
    return types.SimpleNamespace(bodies=("sun", "mars"), gm_m3s2=np.array(gm))


@pytest.mark.parametrize("kwargs, words", [
    ({"ephemeris": _eph(GM[:1])}, "gm_m3s2 has shape"),
    ({"ephemeris": _eph(GM + [1.0])}, "gm_m3s2 has shape"),
    ({"bodies": ("sun", "venus")}, "not in the ephemeris"),
    ({"bodies": ("mars",), "srp": True, "relativity": False}, "need 'sun'"),
    ({"bodies": ("mars",), "srp": False, "relativity": True}, "need 'sun'"),
    ({"area_to_mass_m2kg": math.nan}, "area_to_mass"),
    ({"area_to_mass_m2kg": math.inf}, "area_to_mass"),
    ({"area_to_mass_m2kg": -1e-30}, "area_to_mass"),
    ({"cr": math.nan}, "cr must be finite"),
    ({"cr": -math.inf}, "cr must be finite"),
])
def test_each_bad_argument_alone_is_refused(kwargs, words):
    kw = {"ephemeris": _eph()}
    kw.update(kwargs)
    with pytest.raises(ValueError, match=words):
        Dynamics(**kw)


@pytest.mark.parametrize("kwargs", [{}, {"area_to_mass_m2kg": 0.0}, {"cr": 0.0},
                                    {"bodies": ("mars",), "srp": False, "relativity": False}])
def test_accepted_bounds(kwargs):
    d = Dynamics(_eph(), **kwargs)
    if "bodies" in kwargs:
        assert d.gm.tolist() == [0.0, GM[1]]          # the Sun not attracting: GM 0
    else:
        assert d.gm.tolist() == GM
    assert d.sun_index == 0 and d.gm_sun == GM[0]
