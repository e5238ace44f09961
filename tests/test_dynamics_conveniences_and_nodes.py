"""Dynamics' allocating conveniences outside their domain, the Cr partial without SRP, and the
node-vectorised forces against the one-epoch ones for an analytic ephemeris.

References: the docstrings (`acceleration` raises ValueError outside the ephemeris window, and
names why; `partials` too); physics: without solar radiation pressure the acceleration does not
depend on Cr, so da/dCr is 0 (whatever the output buffer held); NodeDynamics computes "the same
physics as Dynamics" node by node, so for the Sun-only analytic ephemeris of tests/fakes.py
(asked node by node, it has no vectorised evaluator) its accelerations and partials equal
Dynamics.evaluate's at each node, and the point-mass acceleration is -GM r / |r|^3 (1PN off).
"""

from __future__ import annotations

import numpy as np
import pytest

from ephemeris.constants import AU_M, GM_SUN_M3S2
from flightnav.dynamics import Dynamics, NodeDynamics
from fakes import SunOnly


@pytest.fixture(scope="module")
def onboard():
    from ephemeris.onboard import OnboardEphemeris
    return OnboardEphemeris.load_default()


def test_the_conveniences_raise_outside_their_domain_and_say_why(onboard):
    dyn = Dynamics(onboard)
    r = onboard.posvel("earth", 8.6e8)[0] + 1e9
    v = np.zeros(3)
    assert np.all(np.isfinite(dyn.acceleration(8.6e8, r, v)))
    with pytest.raises(ValueError, match="epoch outside the ephemeris window"):
        dyn.acceleration(onboard.end_s + 10 * 86400.0, r, v)
    sun = onboard.posvel("sun", 8.6e8)[0]
    with pytest.raises(ValueError, match="position inside a body"):
        dyn.acceleration(8.6e8, sun + 1e3, v)
    with pytest.raises(ValueError, match=r"status 2 \(2: outside the ephemeris window"):
        dyn.partials(onboard.start_s - 86400.0, r, v)
    with pytest.raises(ValueError, match="status 3"):
        dyn.partials(8.6e8, sun + 1e3, v)


def test_without_srp_the_cr_partial_is_zero_and_cr_changes_nothing():
    dyn = Dynamics(SunOnly(), srp=False, relativity=False)
    r, v = np.array([AU_M, 2e10, -1e10]), np.array([0.0, 3e4, 0.0])
    a1, _, _, dcr = dyn.partials(0.0, r, v, cr=1.0)
    assert np.array_equal(dcr, np.zeros(3))
    assert np.array_equal(a1, dyn.acceleration(0.0, r, v, cr=2.0))
    assert np.allclose(a1, -GM_SUN_M3S2 * r / np.linalg.norm(r) ** 3, rtol=1e-14, atol=0)
    a_out, dcr_out = np.zeros(3), np.full(3, 7.0)
    st, _ = dyn.evaluate(0.0, r, v, 1.2, a_out, None, None, dcr_out)
    assert st == 0 and np.array_equal(dcr_out, np.zeros(3))


@pytest.mark.parametrize("srp, rel", [(True, True), (False, False), (False, True)])
def test_node_forces_equal_the_one_epoch_forces(srp, rel):
    dyn = Dynamics(SunOnly(), srp=srp, relativity=rel)
    rng = np.random.default_rng(3)
    m = 5
    nd = NodeDynamics(dyn, m)
    t = np.linspace(0.0, 86400.0, m)
    assert nd.load_nodes(t) == 0
    R = rng.normal(0, 1, (m, 3)) * AU_M
    V = rng.normal(0, 3e4, (m, 3))
    A = np.zeros((m, 3))
    assert nd.accelerations(R, V, 1.3, A) == 0
    dadr, dadv, dcr = np.zeros((m, 3, 3)), np.zeros((m, 3, 3)), np.full((m, 3), 9.0)
    nd.partials(R, V, 1.3, dadr, dadv, dcr)
    for j in range(m):
        a, pr, pv, pc = dyn.partials(t[j], R[j], V[j], cr=1.3)
        assert np.allclose(A[j], a, rtol=1e-13, atol=0)
        assert np.allclose(dadr[j], pr, rtol=1e-12, atol=1e-30)
        assert np.allclose(dcr[j], pc, rtol=1e-13, atol=0)
        if rel:
            assert np.allclose(dadv[j], pv, rtol=1e-12, atol=1e-40)
    if not srp:
        assert np.array_equal(dcr, np.zeros((m, 3)))
    # more nodes than the work arrays hold: refused, not written past them
    assert nd.load_nodes(np.linspace(0.0, 1.0, m + 1)) != 0
