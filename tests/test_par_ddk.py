"""DDK (Kopeikin 1995, 1996 orientation terms) against PINT's DDKmodel, the independent truth.

At geocentric TOAs (PINT: clock chain off, DE421) PINT's binary delay includes the annual-orbital
parallax seen from the Earth; ours is given the same barycentric times and observer positions
(PINT's `get_barycentric_toas` and `ssb_obs_pos`), so the comparison isolates the binary model.
Tolerance 1 ns (the project's PINT comparisons reach ~0.01-0.1 ns); the annual-orbital parallax
itself is ~100 ns for this J0437-4715-like orbit, so an oracle that left it out would fail, and
the test shows so. At the SSB the full phase is compared (tests/test_par_corpus.py, probe
ddk.par). Ecliptic astrometry (KOM measured in the ecliptic frame) and K96 0 are checked too."""

import io
from pathlib import Path

import numpy as np
import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.pulsars import pulsar_from_files
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel

pytest.importorskip("pint")

from sim.ground.par_pint import pint_text, setup_pint_offline  # noqa: E402

PROBE = Path(__file__).resolve().parent / "data" / "par_probes" / "ddk.par"
TOL_NS = 1.0


def _pint_geocentric(text, n=60, seed=3):
    from astropy.time import Time
    from pint.models import get_model
    from pint.toa import get_TOAs_array

    setup_pint_offline()
    model = get_model(io.StringIO(pint_text(text)))
    rng = np.random.default_rng(seed)
    days = np.sort(rng.uniform(54100.0, 56900.0, n))
    toas = get_TOAs_array(Time(np.floor(days), days - np.floor(days), format="mjd", scale="utc"),
                          obs="geocenter", scale="utc", ephem="de421", include_bipm=False,
                          planets=False)
    comp = model.components["BinaryDDK"]
    pint_delay = np.asarray(comp.binarymodel_delay(toas, None).to_value("s"), dtype=np.float64)
    bary = np.asarray(model.get_barycentric_toas(toas).value, dtype=np.longdouble)
    whole = np.floor(bary)
    t = MissionTime.from_mjd(whole.astype(np.int64), (bary - whole).astype(np.float64))
    observer = np.asarray(toas.table["ssb_obs_pos"].quantity.to_value("m"))
    return t, observer, pint_delay


def _ours(text):
    return TimingModel(ParFile.parse(text, source="ddk.par"))


def test_ddk_binary_delay_seen_from_the_earth_agrees_with_pint():
    text = PROBE.read_text()
    t, observer, pint_delay = _pint_geocentric(text)
    ours = _ours(text)
    err_ns = np.abs(ours.binary_delay_s(t, observer) - pint_delay) * 1e9
    assert err_ns.max() < TOL_NS, err_ns.max()
    # the annual-orbital parallax is what the observer adds: without it, PINT sees the difference
    without_ns = np.abs(ours.binary_delay_s(t) - pint_delay) * 1e9
    assert without_ns.max() > 30.0, without_ns.max()


def test_ddk_ecliptic_and_without_k96_agree_with_pint():
    from ephemeris.par_astrometry import equatorial_astrometry

    base = ParFile.parse(PROBE.read_text())
    astro = equatorial_astrometry(base)
    # the same pulsar in ecliptic coordinates (PINT reads ELONG/ELAT/PMELONG/PMELAT), K96 off
    from astropy.coordinates import SkyCoord
    import astropy.units as u
    from pint.pulsar_ecliptic import PulsarEcliptic

    setup_pint_offline()
    c = SkyCoord(ra=astro.ra_rad * u.rad, dec=astro.dec_rad * u.rad,
                 pm_ra_cosdec=astro.pmra_cosdec_mas_yr * u.mas / u.yr,
                 pm_dec=astro.pmdec_mas_yr * u.mas / u.yr, frame="icrs")
    e = c.transform_to(PulsarEcliptic(ecl="IERS2010"))
    lines = [ln for ln in PROBE.read_text().splitlines()
             if ln.split() and ln.split()[0] not in ("RAJ", "DECJ", "PMRA", "PMDEC")]
    text = "\n".join(lines) + (f"\nELONG {float(e.lon.deg)!r}\nELAT {float(e.lat.deg)!r}\n"
                               f"PMELONG {float(e.pm_lon_coslat.to_value('mas/yr'))!r}\n"
                               f"PMELAT {float(e.pm_lat.to_value('mas/yr'))!r}\nECL IERS2010\n")
    for k96 in ("1", "0"):
        variant = text + f"K96 {k96}\n"
        t, observer, pint_delay = _pint_geocentric(variant, n=30, seed=5)
        err_ns = np.abs(_ours(variant).binary_delay_s(t, observer) - pint_delay) * 1e9
        assert err_ns.max() < TOL_NS, (k96, err_ns.max())


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("PX             6.396\n", ""), "PX"),
    (lambda s: s.replace("PMRA           121.4385\n", ""), "PMRA"),
    (lambda s: s + "SINI 0.67\n", "SINI"),
    (lambda s: s.replace("KIN            137.56\n", ""), "KIN"),
])
def test_ddk_without_what_pint_requires_is_refused_by_name(edit, key):
    with pytest.raises(ParFileError) as err:
        _ours(edit(PROBE.read_text()))
    assert err.value.key == key


def test_ddk_is_refused_for_navigation_by_name(tmp_path):
    """The flight evaluates its timing model at the SSB: a DDK navigation pulsar would lose the
    annual-orbital parallax without a word, so the catalogue entry is refused."""
    text = PROBE.read_text() + ("TYPE ms\nXFLUX 1e-3\nXPULSEDFRAC 0.3\nXDUTY 0.4\nXWIDTH_MS 2\n"
                                "POSERR_MAS 0.05\nSIGMAZ 1e-14\n")
    (tmp_path / "J0437.par").write_text(text)
    profile = Path(__file__).resolve().parents[1] / "ephemeris" / "data" / "profiles"
    with pytest.raises(ParFileError, match="binary model DDK") as err:
        pulsar_from_files(tmp_path / "J0437.par", profile / "J0437-4715.prof")
    # one line naming the file, the BINARY line, what a navigation pulsar may use instead and
    # where a DDK file is timed (the error-message spec: file and field, in one line)
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.split()[:1] == ["BINARY"])
    assert (err.value.line, err.value.key) == (line, "BINARY")
    assert str(err.value) == (
        f"{tmp_path / 'J0437.par'}, line {line}: field BINARY: binary model DDK: its "
        "annual-orbital parallax depends on the observer's position, which the flight's SSB "
        "timing model does not take; a navigation pulsar needs ELL1, ELL1H, DD or BT (xnav par "
        "and xnav toa time DDK files)")


@pytest.mark.slow
def test_ddk_photon_phases_from_the_spacecraft_agree_with_pint(tmp_path):
    """`xnav toa`'s pipeline gives DDK the observer (Fermi, spacecraft-local times and its FT2
    orbit): every photon's absolute phase equals PINT's (photons at Fermi, TZR at GBT) to
    1 ns. The J0030+0451 timing model with a DDK orbit added (PX 3 mas, a nearby-MSP orbit), so
    the annual-orbital parallax is ~30 ns; the orbit makes no claim about the real pulsar."""
    from pint.fermi_toas import get_Fermi_TOAs
    from pint.models import get_model
    from pint.observatory.satellite_obs import get_satellite_observatory

    from sim.formats.ogip_events import read_events
    from sim.formats.orbit import read_orbit
    from sim.ground.toa_pipeline import photon_phases

    real = Path(__file__).resolve().parent / "data" / "real"
    text = (real / "J0030+0451_post.par").read_text().replace(
        "PX                                    0.0", "PX 3.0")
    text += ("BINARY DDK\nPB 5.741046\nA1 3.36669157\nT0 54999.6239\nECC 1.9186e-5\nOM 1.35\n"
             "M2 0.224\nKIN 137.56\nKOM 207.0\n")
    par = tmp_path / "J0030_ddk.par"
    par.write_text(text)
    setup_pint_offline()
    events_path = real / "J0030+0451_w323_ft1weights.fits"
    ft2 = real / "lat_spacecraft_weekly_w323_p202_v001.fits"
    events = read_events(events_path, weight_column="PSRJ0030+0451", apply_gti=False)
    ours = photon_phases(events, par, read_orbit(ft2))
    get_satellite_observatory("Fermi", str(ft2), overwrite=True, apply_gps2utc=False)
    toas = get_Fermi_TOAs(str(events_path), weightcolumn="PSRJ0030+0451", fermiobs="Fermi",
                          ephem="DE421", planets=False)
    model = get_model(io.StringIO(text))
    ph = model.phase(toas, abs_phase=True)
    d = (ours.phase_int - np.asarray(ph.int.value, float)) + (
        ours.phase_frac - np.asarray(ph.frac.value, float))
    assert np.max(np.abs(d)) / model.F0.value * 1e9 < TOL_NS
    # the observer matters: the same photons at the SSB-only model differ from PINT by more
    k0, f0 = ours.model.phase(ours.ssb_tdb)
    d0 = (k0 - np.asarray(ph.int.value, float)) + (f0 - np.asarray(ph.frac.value, float))
    assert np.max(np.abs(d0)) / model.F0.value * 1e9 > 5.0
