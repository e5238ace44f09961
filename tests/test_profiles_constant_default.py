"""A pulse profile given only components has no constant (unpulsed) share by default.

Two von Mises components of weights 2 and 1 and no constant: the normalised shares are 2/3
and 1/3 exactly (fractions of the given weights) and the constant share is 0; with a constant
of 1 the shares are 1/2, 1/4, 1/4.
"""

from ephemeris.profiles import PulseProfile, VonMises


def test_components_only_means_no_constant_share():
    comps = [VonMises(0.2, 0.05, 2.0), VonMises(0.6, 0.1, 1.0)]
    p = PulseProfile(comps)
    assert p.constant == 0.0
    assert [c.weight for c in p.components] == [2.0 / 3.0, 1.0 / 3.0]
    q = PulseProfile(comps, constant=1.0)
    assert q.constant == 0.25 and [c.weight for c in q.components] == [0.5, 0.25]
