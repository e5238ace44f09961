"""Truth SSB phase from PINT, tabulated (sim/truth/pint_phase.py).

Independent references: PINT evaluated directly (honest barycentric TOAs from
`pint.toa.get_TOAs_array`, not the table's grid shortcut) at random off-grid epochs, and
astropy's `SkyCoord.apply_space_motion` for the proper-motion-propagated direction (RA/Dec/PM
parsed by astropy from the .par text, not by `ephemeris.pulsars`).
"""

import zlib

import numpy as np
import pytest

pytest.importorskip("pint")

from ephemeris.timescales import utc_to_mission  # noqa: E402
from sim.scenario.specs import truth_spec  # noqa: E402
from sim.truth import pint_phase as pt  # noqa: E402

NAMES = ("B0531+21", "B0540-69", "B1509-58", "B1821-24", "B1937+21", "J0030+0451",
         "J0205+6449", "J0218+4232", "J0437-4715", "J1012+5307")
CRUISE_START = utc_to_mission("2026-11-01T00:00:00")
CRUISE_DAYS = 280


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    import os

    old = os.environ.get("XNAV_CACHE_DIR")
    os.environ["XNAV_CACHE_DIR"] = str(tmp_path_factory.mktemp("xnav_cache"))
    yield
    if old is None:
        os.environ.pop("XNAV_CACHE_DIR")
    else:
        os.environ["XNAV_CACHE_DIR"] = old


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_table_agrees_with_pint_to_1ns(cache, name):
    """Max |table - PINT| <= 1 ns (phase difference / F0) at 60 random epochs over the cruise.

    Checked at PINT's own (long-double-rounded) epochs, and also at the requested epochs, where
    PINT's ~0.3 ns TDB rounding adds to the difference."""
    par = pt.catalogue_par_path(name)
    t_end = CRUISE_START + CRUISE_DAYS * 86400.0
    table = pt.truth_phase_table(par, CRUISE_START, t_end)
    model = pt.load_pint_model(par)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    t = CRUISE_START + np.sort(rng.uniform(0.0, CRUISE_DAYS * 86400.0, 60))
    mjd_i, mjd_f = t.to_mjd_parts()
    toas = pt.barycentric_toas(mjd_i, mjd_f)
    c_pint, f_pint = pt.pint_phase(model, toas)
    f0 = float(model.F0.value)
    c_tab, f_tab = table.phase(pt.tdbld_to_mission(toas.table["tdbld"]))
    err_ns = np.abs((c_tab - c_pint) + (f_tab - f_pint)) / f0 * 1e9
    c_raw, f_raw = table.phase(t)
    raw_ns = np.abs((c_raw - c_pint) + (f_raw - f_pint)) / f0 * 1e9
    print(f"{name}: max {err_ns.max():.3f} ns at PINT epochs, {raw_ns.max():.3f} ns raw")
    assert err_ns.max() <= 1.0
    assert raw_ns.max() <= 1.0


def test_frequency_is_the_phase_rate(cache):
    """frequency_hz equals the table's phase difference over +-1 s (self-consistency of the
    derivative; the phase itself is checked against PINT above)."""
    table = pt.truth_phase_table(pt.catalogue_par_path("J0437-4715"), CRUISE_START,
                                 CRUISE_START + 10 * 86400.0)
    t = CRUISE_START + np.array([1e4, 3.3e5, 7.7e5])
    cp, fp = table.phase(t + 1.0)
    cm, fm = table.phase(t - 1.0)
    rate = ((cp - cm) + (fp - fm)) / 2.0
    assert np.allclose(table.frequency_hz(t), rate, rtol=0, atol=1e-9)


def test_j0437_direction_in_2027_moved_by_its_proper_motion(cache):
    """The truth direction of J0437-4715 in 2027 is the POSEPOCH direction moved by the proper
    motion: compared with astropy SkyCoord.apply_space_motion (RA/Dec/PM/PX from the .par text)."""
    import astropy.units as u
    from astropy.coordinates import SkyCoord
    from astropy.time import Time

    from sim.truth.pint_phase import catalogue_par_path

    fields = {}
    for line in catalogue_par_path("J0437-4715").read_text().splitlines():
        tok = line.split("#")[0].split()
        if len(tok) >= 2:
            fields[tok[0]] = tok[1]
    epoch = Time(float(fields["POSEPOCH"]), format="mjd", scale="tdb")
    sc = SkyCoord(fields["RAJ"], fields["DECJ"], unit=(u.hourangle, u.deg), frame="icrs",
                  pm_ra_cosdec=float(fields["PMRA"]) * u.mas / u.yr,
                  pm_dec=float(fields["PMDEC"]) * u.mas / u.yr,
                  distance=(1000.0 / float(fields["PX"])) * u.pc,
                  radial_velocity=0 * u.km / u.s, obstime=epoch)
    t = utc_to_mission("2027-03-01T00:00:00")
    table = pt.truth_phase_table(catalogue_par_path("J0437-4715"), t - 86400.0, t + 86400.0)
    ours = table.direction_icrf(t)
    moved = sc.apply_space_motion(new_obstime=Time("2027-03-01T00:00:00", scale="utc"))
    ref = moved.cartesian.xyz.value / np.linalg.norm(moved.cartesian.xyz.value)
    start = sc.cartesian.xyz.value / np.linalg.norm(sc.cartesian.xyz.value)
    sep_uas = np.degrees(_angle(ours, ref)) * 3.6e9
    moved_arcsec = np.degrees(_angle(ours, start)) * 3600.0
    pm_total = np.hypot(float(fields["PMRA"]), float(fields["PMDEC"])) * 1e-3     # arcsec/yr
    years = (Time("2027-03-01", scale="utc") - epoch).to_value(u.yr)
    assert sep_uas < 100.0                      # agrees with astropy to 0.1 mas
    assert moved_arcsec == pytest.approx(pm_total * years, rel=2e-3)
    assert moved_arcsec > 3.5                   # the 3.9 arcsec the flight software ignored


def _angle(a, b):
    """Angle between unit vectors, accurate for tiny angles (arccos of a dot product is not)."""
    return 2.0 * np.arcsin(np.linalg.norm(np.asarray(a) - np.asarray(b)) / 2.0)


def test_unknown_key_is_refused_by_name(tmp_path):
    """A key PINT does not know is refused with file, line and key."""
    src = pt.catalogue_par_path("B1937+21").read_text()
    bad = tmp_path / "bad.par"
    bad.write_text(src + "FOOBARKEY 1.0\n")
    with pytest.raises(pt.PintParError, match=r"bad.par:\d+: key FOOBARKEY"):
        pt.load_pint_model(bad)


def test_warm_cache_is_fast_and_identical(cache, monkeypatch):
    """A second call loads the same arrays from the cache without PINT (PINT made unusable)."""
    par = pt.catalogue_par_path("B1821-24")
    a = pt.truth_phase_table(par, CRUISE_START, CRUISE_START + 30 * 86400.0)

    def no_pint(*_a, **_k):
        raise AssertionError("PINT used although the table was cached")

    monkeypatch.setattr(pt, "load_pint_model", no_pint)
    monkeypatch.setattr(pt, "build_table_arrays", no_pint)
    b = pt.truth_phase_table(par, CRUISE_START, CRUISE_START + 30 * 86400.0)
    assert np.array_equal(a.coef, b.coef) and np.array_equal(a.int0, b.int0)


def test_a_shorter_span_reuses_the_cached_blocks_and_the_seams_are_continuous(cache, monkeypatch):
    """Blocks are cached per 64 days: a sub-span of a built table needs no PINT; across a block
    seam the phase is continuous with the frequency (PINT's own phase at the seam, both sides)."""
    par = pt.catalogue_par_path("B1937+21")
    long = pt.truth_phase_table(par, CRUISE_START, CRUISE_START + 130 * 86400.0)

    def no_pint(*_a, **_k):
        raise AssertionError("PINT used although the blocks were cached")

    monkeypatch.setattr(pt, "load_pint_model", no_pint)
    short = pt.truth_phase_table(par, CRUISE_START + 70 * 86400.0, CRUISE_START + 75 * 86400.0)
    t = CRUISE_START + 72.3 * 86400.0
    assert np.array_equal(np.stack(long.phase(t)), np.stack(short.phase(t)))
    seam = long.t0 + float(pt.BLOCK_DAYS * 86400)
    assert long.t0 < CRUISE_START < seam < long.t_end
    c1, f1 = long.phase(seam - 1e-3)
    c2, f2 = long.phase(seam + 1e-3)
    step = float((c2 - c1) + (f2 - f1))
    expected = 2e-3 * float(long.frequency_hz(seam))
    assert abs(step - expected) * 1e9 / float(long.frequency_hz(seam)) < 1.0   # < 1 ns


@pytest.mark.slow
def test_the_worlds_truth_phase_is_pints_for_all_ten_pulsars(cache):
    """`[truth] phase_model = "pint"`: the phase the photon generator evaluates
    (`World.truths[name].phase`, noise off) agrees with PINT itself (direct barycentric TOAs) to
    <= 1 ns at 40 random epochs over a 280-day cruise, for all ten catalogue pulsars."""
    from sim.scenario import schema as scenario
    from sim.truth.world import build_world

    scn = scenario.load_default().replace(schedule={"pulsars": list(NAMES)},
                                          truth={"phase_model": "pint", "pulsar_noise": False})
    world = build_world(truth_spec(scn))
    start = world.t0
    for name in NAMES:
        model = pt.load_pint_model(pt.catalogue_par_path(name))
        rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
        t = start + np.sort(rng.uniform(0.0, CRUISE_DAYS * 86400.0, 40))
        toas = pt.barycentric_toas(*t.to_mjd_parts())
        c_pint, f_pint = pt.pint_phase(model, toas)
        c_w, f_w = world.truths[name].phase(pt.tdbld_to_mission(toas.table["tdbld"]))
        err_ns = np.abs((c_w - c_pint) + (f_w - f_pint)) / float(model.F0.value) * 1e9
        assert err_ns.max() <= 1.0, (name, err_ns.max())
