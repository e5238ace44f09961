"""Formats: bad real-data input refused in one line, OEM round trip, the observer TDB term.

Truth: the `oem` library's own reader (OEM), astropy's location-aware TT -> TDB (ERFA dtdb) for
the observer term; bad-input cases are real files with one keyword/column removed or changed.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from astropy.io import fits

from cli_errors import DATA, J0218_PAR, NICER, one_line_error

FERMI = DATA / "J0030+0451_w323_ft1weights.fits"
FT2 = DATA / "lat_spacecraft_weekly_w323_p202_v001.fits"
J0030_PAR = DATA / "J0030+0451_post.par"


def _edited(tmp_path, src, edit, name="edited.fits"):
    out = tmp_path / name
    with fits.open(src) as hdul:
        edit(hdul)
        hdul.writeto(out)
    return out


def test_fits_without_events_refused(tmp_path, capsys):
    """A FITS file whose tables are not EVENTS (the FT2 file) is refused naming EVENTS."""
    err = one_line_error(capsys, ["toa", "--events", str(FT2), "--par", str(J0030_PAR)])
    assert "no EVENTS extension" in err


def test_missing_time_column_refused(tmp_path, capsys):
    def drop_time(hdul):
        cols = [c for c in hdul["EVENTS"].columns if c.name != "TIME"]
        new = fits.BinTableHDU.from_columns(cols, header=hdul["EVENTS"].header, name="EVENTS")
        hdul["EVENTS"] = new
    bad = _edited(tmp_path, NICER, drop_time)
    err = one_line_error(capsys, ["toa", "--events", str(bad), "--par", str(J0218_PAR)])
    assert "column TIME missing" in err


def test_missing_mjdref_refused(tmp_path, capsys):
    def drop(hdul):
        for key in ("MJDREFI", "MJDREFF", "MJDREF"):
            for h in hdul:
                h.header.remove(key, ignore_missing=True, remove_all=True)
    bad = _edited(tmp_path, NICER, drop)
    err = one_line_error(capsys, ["toa", "--events", str(bad), "--par", str(J0218_PAR)])
    assert "MJDREF" in err and "missing" in err


@pytest.mark.parametrize("timesys", ["UTC", "TAI", "GPS"])
def test_unknown_timesys_refused_by_name(tmp_path, capsys, timesys):
    def set_sys(hdul):
        hdul["EVENTS"].header["TIMESYS"] = timesys
    bad = _edited(tmp_path, NICER, set_sys)
    err = one_line_error(capsys, ["toa", "--events", str(bad), "--par", str(J0218_PAR)])
    assert f"TIMESYS {timesys} not supported" in err


def test_local_events_without_orbit_refused(capsys):
    err = one_line_error(capsys, ["toa", "--events", str(FERMI), "--par", str(J0030_PAR),
                                  "--weight-column", "PSRJ0030+0451"])
    assert "TIMEREF LOCAL" in err and "orbit" in err


def test_orbit_not_covering_events_refused(tmp_path, capsys):
    """An FT2 file cut to its first 200 rows (100 minutes) does not cover the week's photons."""
    def cut(hdul):
        hdul["SC_DATA"] = fits.BinTableHDU(hdul["SC_DATA"].data[:200],
                                           header=hdul["SC_DATA"].header, name="SC_DATA")
    short = _edited(tmp_path, FT2, cut, "short_ft2.fits")
    err = one_line_error(capsys, ["toa", "--events", str(FERMI), "--par", str(J0030_PAR),
                                  "--orbit", str(short), "--weight-column", "PSRJ0030+0451"])
    assert "orbit does not cover" in err


def test_tim_reader_refuses_unsupported_command(tmp_path):
    from sim.formats import FormatError
    from sim.formats.tim import read_tim

    p = tmp_path / "x.tim"
    p.write_text("FORMAT 1\nJUMP\nx 0.0 55000.1 1.0 @\n")
    with pytest.raises(FormatError, match="line 2"):
        read_tim(p)


# ---- OEM ------------------------------------------------------------------------------------------

def _records(n=40, step_s=600.0):
    from flightnav.interfaces import NAV_SOLUTION_DTYPE

    rec = np.zeros(n, NAV_SOLUTION_DTYPE)
    t_rel = step_s * np.arange(n)
    rec["t_sec"] = np.int64(8.0e8) + t_rel.astype(np.int64)
    rec["t_frac"] = 0.125
    # A circular heliocentric-like orbit about the SSB (radius 1 AU, period 1 year)
    w = 2 * np.pi / (365.25 * 86400.0)
    radius = 1.495978707e11
    t = t_rel + 0.125
    rec["x"][:, 0] = radius * np.cos(w * t)
    rec["x"][:, 1] = radius * np.sin(w * t)
    rec["x"][:, 3] = -radius * w * np.sin(w * t)
    rec["x"][:, 4] = radius * w * np.cos(w * t)
    a = np.random.default_rng(3).normal(size=(n, 6, 6))
    rec["P"][:, :6, :6] = a @ a.transpose(0, 2, 1) * 1e4
    return rec, (radius, w)


def test_oem_text_is_the_library_writers_byte_for_byte(tmp_path):
    """Our KVN text (formatted with numpy, for speed) equals what the `oem` package itself
    writes for the same message: the package reads our file and saves it again (its own
    `save_as`, an independent formatter), and the two files are identical."""
    from oem import OrbitEphemerisMessage

    from sim.formats.oem import write_oem

    rec, _ = _records()
    ours = tmp_path / "ours.oem"
    write_oem(ours, rec, creation_date="2026-12-16T00:00:00.000000")
    theirs = tmp_path / "theirs.oem"
    OrbitEphemerisMessage.open(str(ours)).save_as(str(theirs), file_format="kvn")
    assert ours.read_bytes() == theirs.read_bytes()


def test_oem_round_trip_through_the_library(tmp_path):
    """Written KVN has a COVARIANCE block; the `oem` library reads states and full 6x6
    covariances back (SI -> km conversion undone) and our reader agrees."""
    from oem import OrbitEphemerisMessage

    from ephemeris.timescales import MissionTime
    from sim.formats.oem import read_oem, write_oem

    rec, _ = _records()
    path = tmp_path / "nav.oem"
    write_oem(path, rec)
    text = path.read_text()
    assert "COVARIANCE_START" in text and "TIME_SYSTEM = TDB" in text
    msg = OrbitEphemerisMessage.open(str(path))
    seg = next(iter(msg.segments))
    states = list(seg.states)
    covs = list(seg.covariances)
    assert len(states) == len(covs) == len(rec)
    lib_xv = np.array([np.concatenate([s.position, s.velocity]) for s in states]) * 1e3
    np.testing.assert_allclose(lib_xv, rec["x"][:, :6], rtol=1e-13, atol=1e-6)
    lib_p = np.array([c.matrix for c in covs]) * 1e6
    np.testing.assert_allclose(lib_p, rec["P"][:, :6, :6], rtol=1e-13, atol=1e-9)
    t, xv, p = read_oem(path)
    dt = t - MissionTime(rec["t_sec"], rec["t_frac"])
    assert np.max(np.abs(dt)) < 1e-6          # OEM epochs carry microseconds
    np.testing.assert_allclose(p, rec["P"][:, :6, :6], rtol=1e-13, atol=1e-9)


def test_oem_trajectory_interface_and_interpolation(tmp_path):
    """load_oem_trajectory matches the analytic circular orbit between nodes (< 1 m) and
    carries the Trajectory interface."""
    from sim.formats.oem import utc_iso, write_oem
    from sim.truth.oem_trajectory import load_oem_trajectory
    from sim.truth.kinematics import Trajectory

    rec, (radius, w) = _records()
    path = tmp_path / "nav.oem"
    write_oem(path, rec)
    traj = load_oem_trajectory(path)
    assert isinstance(traj, Trajectory)
    t = traj.t_start_s + np.linspace(100.0, traj.t_end_s - traj.t_start_s - 100.0, 57)
    r, v = traj.state(t)
    tr = t - (8.0e8)
    exact = radius * np.stack([np.cos(w * tr), np.sin(w * tr)], axis=-1)
    assert np.max(np.linalg.norm(r[:, :2] - exact, axis=-1)) < 1.0
    assert np.all(np.isfinite(traj.tdb_minus_tau_s(t)))
    iso = utc_iso(rec[:2])
    assert len(iso) == 2 and iso[0].startswith("2025-05-08T")


def test_observer_tdb_term_matches_astropy_ground_site():
    """tt_to_mission_at_observer vs astropy Time(location=...).tdb (ERFA dtdb) for a ground
    site over two days: within 1 ns (the term itself is ~2 us)."""
    import astropy.units as u
    from astropy.coordinates import EarthLocation
    from astropy.time import Time

    from ephemeris.observer_time import tt_to_mission_at_observer
    from ephemeris.timescales import MissionTime, tt_to_mission

    loc = EarthLocation.from_geodetic(-79.8398 * u.deg, 38.4331 * u.deg, 807 * u.m)
    t = Time(58000 + np.linspace(0, 2, 97), format="mjd", scale="tt", location=loc)
    ref = t.tdb
    r = loc.get_gcrs_posvel(t)[0].xyz.to_value(u.m).T
    ours = tt_to_mission_at_observer(t.jd1, t.jd2, r)
    truth = MissionTime.from_jd(ref.jd1, ref.jd2)
    assert np.max(np.abs(ours - truth)) < 1e-9
    assert np.max(np.abs(tt_to_mission(t.jd1, t.jd2) - truth)) > 1e-6


def test_gti_and_band_cuts_on_nicer(tmp_path):
    """GTIs read from the file keep all its (cleaned) events; a PI band cut counts what it drops."""
    from sim.formats.ogip_events import read_events

    ev = read_events(NICER)
    assert len(ev) == ev.n_rows == 3361 and ev.n_outside_gti == 0 and len(ev.gti_start) == 42
    with fits.open(NICER) as h:
        pi = np.asarray(h["EVENTS"].data["PI"])
    cut = read_events(NICER, energy_range_kev=(1.0, 3.0))
    assert len(cut) == int(np.sum((pi >= 100) & (pi < 300)))
    assert cut.n_outside_band == 3361 - len(cut)
    shutil.rmtree(tmp_path, ignore_errors=True)


@pytest.mark.slow
def test_template_mismatch_statistic_is_calibrated():
    """Under the fitted model the mismatch chi-square averages its dof (truth: the chi-square
    distribution). Photons drawn from the J0030 template with the real file's weights."""
    from flightnav.toa import ToaEstimator
    from sim.formats.ogip_events import read_events
    from sim.formats.templates import read_gauss_template
    from sim.ground.toa_pipeline import template_mismatch
    from sim.ground.weighted_toa import estimate_weighted

    TRIALS = 60
    g = read_gauss_template(DATA / "templateJ0030.3gauss")
    tpl = g.pulse_template()
    w_all = read_events(DATA / "J0030+0451_P8_15.0deg_239557517_458611204_ft1weights_GEO_wt"
                        ".gt.0.4.fits", weight_column="PSRJ0030+0451").weights
    rng = np.random.default_rng(11)
    grid = np.arange(65536) / 65536
    cdf = np.cumsum(g.density(grid))
    cdf /= cdf[-1]
    est = ToaEstimator(tpl, max_events=1000)
    weighted, plain = [], []
    for _ in range(TRIALS):
        w = rng.choice(w_all, 1000)
        ph = np.where(rng.random(1000) < w, np.interp(rng.random(1000), cdf, grid),
                      rng.random(1000))
        r = estimate_weighted(tpl, ph, w)
        weighted.append(template_mismatch(tpl, ph, w, r.theta_cycles, r.pulsed_fraction))
        u = est.estimate_phases(ph)
        plain.append(template_mismatch(tpl, ph, None, u.theta_cycles, u.pulsed_fraction))
    dof = weighted[0]["dof"]
    tol = 3.0 * np.sqrt(2.0 * dof / TRIALS)
    assert abs(np.mean([m["chi2"] for m in weighted]) - dof) < tol
    assert abs(np.mean([m["chi2"] for m in plain]) - dof) < tol


def test_fporbit_reader_matches_pint(tmp_path):
    """A NICER-style FPorbit file (ORBIT table; positions from the real FT2) read by us and by
    PINT's satellite observatory: interpolated positions agree to < 5 cm."""
    pytest.importorskip("pint")
    import logging

    from pint.observatory.satellite_obs import get_satellite_observatory

    from sim.formats.orbit import read_orbit

    logging.getLogger("pint").setLevel(logging.ERROR)
    with fits.open(FT2) as h:
        d = h["SC_DATA"].data[:400]
        hdr = h["SC_DATA"].header
        t = np.asarray(d["START"], np.float64)
        r = np.asarray(d["SC_POSITION"], np.float64)
    v = np.gradient(r, t, axis=0)
    cols = [fits.Column(name="TIME", format="D", array=t, unit="s")]
    cols += [fits.Column(name=n, format="D", array=r[:, i], unit="m") for i, n in
             enumerate("XYZ")]
    cols += [fits.Column(name=n, format="D", array=v[:, i], unit="m/s") for i, n in
             enumerate(("Vx", "Vy", "Vz"))]
    orb = fits.BinTableHDU.from_columns(cols, name="ORBIT")
    for key in ("MJDREFI", "MJDREFF", "TIMESYS", "TIMEREF", "TIMEZERO", "TIMEUNIT"):
        orb.header[key] = hdr[key]
    path = tmp_path / "ni.orb"
    fits.HDUList([fits.PrimaryHDU(), orb]).writeto(path)
    ours = read_orbit(path)
    assert ours.kind == "FPORBIT"
    obs = get_satellite_observatory("nicer_xnav_test", str(path), overwrite=True,
                                    apply_gps2utc=False)
    from astropy.time import Time

    mid = ours.times[10] + np.linspace(0.0, 300 * 30.0, 173)
    jd1, jd2 = mid.to_jd()
    theirs = obs.get_gcrs(Time(jd1, jd2, format="jd", scale="tt")).to_value("m").T
    # both are interpolating cubic splines (scipy not-a-knot vs FITPACK on MJD): 5 cm = 0.17 ns
    assert np.max(np.linalg.norm(ours.position_m(mid) - theirs, axis=-1)) < 0.05
