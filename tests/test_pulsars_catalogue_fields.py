"""Catalogue pulsars built from their .par files: proper motion in SI, and bad X-ray fields
refused naming the file, line and field.

Truth for the proper motion: the PMRA / PMDEC numbers as written in the shipped .par text
(read here by splitting the line, not by our reader) converted by astropy.units from mas/yr
(Julian year) to rad/s.
"""

import shutil

import astropy.units as u
import pytest

from ephemeris.par_keys import ParFileError
from ephemeris.pulsars import get_pulsar, pulsar_from_files


def _profile_path(par_path):
    return str(par_path).replace("/pulsars/", "/profiles/").replace(".par", ".prof")


def _par_value(path, key):
    for line in open(path, encoding="utf-8"):
        parts = line.split()
        if parts and parts[0] == key:
            return float(parts[1])
    raise KeyError(key)


@pytest.mark.parametrize("name", ["J0437-4715", "B1937+21", "B0531+21"])
def test_proper_motion_of_a_pulsar_built_from_its_files(name):
    path = get_pulsar(name).par.source
    # built afresh from its files (the catalogue itself is cached at first use)
    psr = pulsar_from_files(path, _profile_path(path))
    to_rad_s = (1.0 * u.mas / u.yr).to_value(u.rad / u.s)
    want_dec = _par_value(path, "PMDEC") * to_rad_s
    assert want_dec != 0.0
    assert psr.pm_dec_rad_s == pytest.approx(want_dec, rel=1e-12, abs=0.0)
    if psr.par.get_float("PMRA", 0.0) != 0.0 and "ELONG" not in psr.par:
        want_ra = _par_value(path, "PMRA") * to_rad_s
        assert psr.pm_ra_cosdec_rad_s == pytest.approx(want_ra, rel=1e-12, abs=0.0)


@pytest.mark.parametrize("key, value", [("XPULSEDFRAC", "1.5"), ("XPULSEDFRAC", "0"),
                                        ("XDUTY", "1.0")])
def test_bad_x_ray_field_is_refused_by_file_line_and_field(tmp_path, key, value):
    src = get_pulsar("J0437-4715")
    lines = open(src.par.source, encoding="utf-8").read().splitlines()
    lineno = next(i for i, ln in enumerate(lines, 1) if ln.split()[:1] == [key])
    lines[lineno - 1] = f"{key} {value}"
    par = tmp_path / "J0437-4715.par"
    par.write_text("\n".join(lines) + "\n", encoding="utf-8")
    profile = tmp_path / "J0437-4715.prof"
    shutil.copy(_profile_path(src.par.source), profile)
    with pytest.raises(ParFileError) as err:
        pulsar_from_files(par, profile)
    assert err.value.line == lineno and err.value.key == key
    assert f"line {lineno}" in str(err.value) and str(par) in str(err.value)


@pytest.mark.parametrize("key", ["XFLUX", "TYPE", "XDUTY"])
def test_a_missing_catalogue_field_is_refused_naming_the_file_and_field(tmp_path, key):
    # reference: the catalogue file format (docs/interfaces.md: a navigation pulsar's .par holds
    # its X-ray fields); the error-message spec: one line naming the file and the field
    src = get_pulsar("J0437-4715")
    lines = open(src.par.source, encoding="utf-8").read().splitlines()
    par = tmp_path / "J0437-4715.par"
    par.write_text("\n".join(ln for ln in lines if ln.split()[:1] != [key]) + "\n",
                   encoding="utf-8")
    profile = tmp_path / "J0437-4715.prof"
    shutil.copy(_profile_path(src.par.source), profile)
    with pytest.raises(ParFileError) as err:
        pulsar_from_files(par, profile)
    assert (err.value.source, err.value.line, err.value.key) == (str(par), None, key)
    assert str(err.value) == f"{par}: field {key}: missing catalogue field"


def test_without_px_the_distance_field_is_required(tmp_path):
    src = get_pulsar("J0437-4715")
    lines = open(src.par.source, encoding="utf-8").read().splitlines()
    par = tmp_path / "J0437-4715.par"
    par.write_text("\n".join(ln for ln in lines if ln.split()[:1] not in (["PX"], ["DIST_KPC"]))
                   + "\n", encoding="utf-8")
    profile = tmp_path / "J0437-4715.prof"
    shutil.copy(_profile_path(src.par.source), profile)
    with pytest.raises(ParFileError) as err:
        pulsar_from_files(par, profile)
    assert str(err.value) == f"{par}: field DIST_KPC: missing catalogue field"


@pytest.mark.parametrize("key, value, refused", [("XPULSEDFRAC", "1.0", False),
                                                 ("XPULSEDFRAC", "1e-9", False),
                                                 ("XDUTY", "0.0", True), ("XDUTY", "0.999", False),
                                                 ("XDUTY", "1e-9", False)])
def test_x_ray_field_bounds(tmp_path, key, value, refused):
    # reference: the documented ranges, pulsed fraction in (0, 1] (all of the flux may be
    # pulsed), duty cycle in (0, 1) (a pulse that fills the cycle is no pulse)
    src = get_pulsar("J0437-4715")
    lines = [f"{key} {value}" if ln.split()[:1] == [key] else ln
             for ln in open(src.par.source, encoding="utf-8").read().splitlines()]
    par = tmp_path / "J0437-4715.par"
    par.write_text("\n".join(lines) + "\n", encoding="utf-8")
    profile = tmp_path / "J0437-4715.prof"
    shutil.copy(_profile_path(src.par.source), profile)
    if refused:
        with pytest.raises(ParFileError, match=f"field {key}: duty cycle {float(value)} outside"):
            pulsar_from_files(par, profile)
    else:
        psr = pulsar_from_files(par, profile)
        assert psr.par.get_float(key) == float(value)


def test_with_a_positive_px_no_distance_field_is_needed(tmp_path):
    # reference: the catalogue's distance is 1 / PX when PX > 0 (docs: DIST_KPC only without it)
    src = get_pulsar("J0437-4715")
    lines = open(src.par.source, encoding="utf-8").read().splitlines()
    assert any(ln.split()[:1] == ["PX"] and float(ln.split()[1]) > 0 for ln in lines)
    par = tmp_path / "J0437-4715.par"
    par.write_text("\n".join(ln for ln in lines if ln.split()[:1] != ["DIST_KPC"]) + "\n",
                   encoding="utf-8")
    profile = tmp_path / "J0437-4715.prof"
    shutil.copy(_profile_path(src.par.source), profile)
    assert pulsar_from_files(par, profile).distance_m > 0.0
