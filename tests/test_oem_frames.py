"""`read_oem` converts what it accepts to SSB/ICRF: CENTER_NAME SUN and REF_FRAME EME2000.

Independent references: the Sun's barycentric state from astropy's solar-system module reading
the same DE421 kernel (not our `ephemeris.planets`), and the IAU 2000 frame-bias matrix built
here from the IERS Conventions angles (xi0 = dpsi_bias sin(eps0) with dpsi_bias = -41.775 mas
and eps0 = 84381.448 arcsec, i.e. -16.617 mas; eta0 = -6.8192 mas; dalpha0 = -14.6 mas;
B = R1(-eta0) R2(xi0) R3(dalpha0)), not ERFA's bp00 that the reader uses.
"""

import numpy as np
from astropy.coordinates import get_body_barycentric_posvel
from astropy.time import Time

from ephemeris.planets import de421_path
from ephemeris.timescales import MissionTime, mission_to_astropy
from sim.formats.oem import read_oem, write_oem_states

MAS = np.pi / 180 / 3600e3


def _r(axis, a):
    """Passive rotation matrix R_axis(a) (rotation of the axes by a)."""
    c, s = np.cos(a), np.sin(a)
    m = {1: [[1, 0, 0], [0, c, s], [0, -s, c]], 2: [[c, 0, -s], [0, 1, 0], [s, 0, c]],
         3: [[c, s, 0], [-s, c, 0], [0, 0, 1]]}[axis]
    return np.array(m)


def _states():
    """Random states (not one trajectory: read with check_dynamics=False, the frame conversions
    being the point here, not the kinematics)."""
    t = MissionTime.from_seconds(8.47e8 + np.arange(8) * 3600.0)
    rng = np.random.default_rng(0)
    xv = np.hstack([rng.normal(0, 1.5e11, (8, 3)), rng.normal(0, 3e4, (8, 3))])
    return t, xv


def _rewrite(src, dst, old, new):
    dst.write_text(src.read_text().replace(old, new))


def test_sun_centred_oem_moved_to_the_ssb(tmp_path):
    t, xv = _states()
    pos, vel = get_body_barycentric_posvel("sun", mission_to_astropy(t),
                                           ephemeris=str(de421_path()))
    sun = np.hstack([pos.xyz.to_value("m").T, vel.xyz.to_value("m/s").T])
    write_oem_states(tmp_path / "a.oem", t, xv - sun)
    _rewrite(tmp_path / "a.oem", tmp_path / "sun.oem", "SOLAR SYSTEM BARYCENTER", "SUN")
    _, back, _ = read_oem(tmp_path / "sun.oem", check_dynamics=False)
    assert np.max(np.abs(back[:, :3] - xv[:, :3])) < 0.01          # m (15-digit KVN)
    assert np.max(np.abs(back[:, 3:] - xv[:, 3:])) < 1e-8          # m/s


def test_eme2000_oem_rotated_to_icrf(tmp_path):
    t, xv = _states()
    xi0 = -41.775 * MAS * np.sin(84381.448e3 * MAS)
    b = _r(1, 6.8192 * MAS) @ _r(2, xi0) @ _r(3, -14.6 * MAS)          # v_eme = B v_icrf
    rot = np.kron(np.eye(2), b)
    cov = np.tile(np.diag([1e6, 4e6, 9e6, 1e-4, 4e-4, 9e-4]), (8, 1, 1))
    write_oem_states(tmp_path / "a.oem", t, xv @ rot.T, rot @ cov @ rot.T)
    _rewrite(tmp_path / "a.oem", tmp_path / "eme.oem", "REF_FRAME = ICRF", "REF_FRAME = EME2000")
    _, back, cov_back = read_oem(tmp_path / "eme.oem", check_dynamics=False)
    # unconverted, the 23 mas bias would move 1.5e11 m by ~17 km
    assert np.max(np.abs(back[:, :3] - xv[:, :3])) < 0.01
    assert np.max(np.abs(back[:, 3:] - xv[:, 3:])) < 1e-8
    assert np.allclose(cov_back, cov, rtol=1e-9, atol=1e-12)
