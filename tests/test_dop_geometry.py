"""PDOP/GDOP: the paper's Table 4 values from ATNF positions, and geometry invariants."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ephemeris.constants import OBLIQUITY_J2000_RAD
from flightnav.status import DopStatus
from sim.analysis.dop import dilution_of_precision, gdop, pdop

# ATNF pulsar catalogue (psrcat v1.59; Manchester et al. 2005) J2000 positions, typed in here.
_RADEC = {
    "B1937+21": ("19:39:38.561", "+21:34:59.13"),
    "B0531+21": ("05:34:31.973", "+22:00:52.06"),
    "B1821-24": ("18:24:32.008", "-24:52:10.83"),
    "J0437-4715": ("04:37:15.896", "-47:15:09.11"),
    "J1012+5307": ("10:12:33.44", "+53:07:02.3"),
}


def _ecliptic_unit_vector(ra: str, dec: str) -> np.ndarray:
    h, m, s = (float(x) for x in ra.split(":"))
    sign = -1.0 if dec.startswith("-") else 1.0
    d, dm, ds = (abs(float(x)) for x in dec.split(":"))
    alpha = np.radians(15.0 * (h + m / 60 + s / 3600))
    delta = sign * np.radians(d + dm / 60 + ds / 3600)
    v = np.array([np.cos(delta) * np.cos(alpha), np.cos(delta) * np.sin(alpha), np.sin(delta)])
    c, s_ = np.cos(OBLIQUITY_J2000_RAD), np.sin(OBLIQUITY_J2000_RAD)
    return np.array([[1, 0, 0], [0, c, s_], [0, -s_, c]]) @ v


def _vectors(names):
    return np.array([_ecliptic_unit_vector(*_RADEC[n]) for n in names])


@pytest.mark.parametrize("names, clock, paper, ours", [
    (("B1937+21", "B1821-24", "J0437-4715"), False, 2.9, 2.89),
    (("B1937+21", "B0531+21", "J0437-4715"), False, 2.6, 2.56),
])
def test_pdop_matches_paper_table4(names, clock, paper, ours):
    value = pdop(_vectors(names), estimate_clock=clock)
    assert abs(value - paper) < 0.05
    assert value == pytest.approx(ours, abs=0.006)       # docs/physics.md section 9


def test_gdop_matches_paper_table4():
    value = gdop(_vectors(("B1937+21", "B1821-24", "J1012+5307", "J0437-4715")))
    assert abs(value - 2.6) < 0.05
    assert value == pytest.approx(2.60, abs=0.006)


def test_orthogonal_triad_has_pdop_sqrt3_and_is_rotation_invariant():
    eye = np.eye(3)
    assert pdop(eye) == pytest.approx(np.sqrt(3.0), rel=1e-12)
    rot = Rotation.from_euler("zyx", [0.3, -1.1, 2.0]).as_matrix()
    n = _vectors(("B1937+21", "B1821-24", "J1012+5307", "J0437-4715"))
    a, b = dilution_of_precision(n, True), dilution_of_precision(n @ rot.T, True)
    assert a.status == b.status == DopStatus.OK
    assert a.gdop == pytest.approx(b.gdop, rel=1e-10)
    assert a.gdop ** 2 == pytest.approx(a.pdop ** 2 + a.tdop ** 2, rel=1e-12)


def test_gdop_equals_pdop_without_clock_and_more_pulsars_never_hurt():
    n4 = _vectors(("B1937+21", "B1821-24", "J1012+5307", "J0437-4715"))
    d3 = dilution_of_precision(n4[:3], False)
    assert d3.gdop == d3.pdop and np.isnan(d3.tdop)
    n5 = np.vstack([n4, _vectors(("B0531+21",))])
    assert pdop(n5, True) <= pdop(n4, True)


def test_bad_geometries_report_status_not_exceptions():
    assert dilution_of_precision(np.eye(3), True).status == DopStatus.TOO_FEW_PULSARS
    assert np.isnan(gdop(np.eye(3)))
    coplanar = np.array([[1.0, 0, 0], [0, 1.0, 0], [np.sqrt(0.5), np.sqrt(0.5), 0]])
    result = dilution_of_precision(coplanar, False)
    assert result.status == DopStatus.SINGULAR_GEOMETRY and np.isnan(result.pdop)
