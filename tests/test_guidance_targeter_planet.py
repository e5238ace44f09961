"""A B-plane targeter for a planet the onboard ephemeris lacks is refused, naming its bodies.

The expectation is the ephemeris's own body list (as loaded from the shipped onboard file)
in the message, and ValueError (a configuration error of the caller, at construction).
"""

import pytest

from ephemeris.onboard import OnboardEphemeris
from flightnav.dynamics import Dynamics
from flightnav.guidance import BPlaneTargeter, TargetingConfig
from flightnav.propagator import FixedStepPropagator


def test_planet_not_in_the_ephemeris_is_refused_with_the_body_list():
    eph = OnboardEphemeris.load_default()
    prop = FixedStepPropagator(Dynamics(eph, area_to_mass_m2kg=0.01, cr=1.3, srp=True),
                               step_s=86400.0)
    with pytest.raises(ValueError) as err:
        BPlaneTargeter(prop, TargetingConfig(planet="vulcan"))
    msg = str(err.value)
    assert "'vulcan'" in msg and f"({', '.join(eph.bodies)})" in msg
