"""The pulsar distance: 1/PX when PX > 0, else DIST_KPC, else infinite.

Truth: astropy.units' kpc (and its parallax equivalency for 1 / PX), from the numbers as
written here; J0437-4715's file with its PX line set to 0 falls back to its DIST_KPC.
"""

import math

import astropy.units as u
import pytest

from ephemeris.par_astrometry import distance_m
from ephemeris.parfile import ParFile
from ephemeris.pulsars import get_pulsar


def _par(px_line):
    lines = open(get_pulsar("J0437-4715").par.source, encoding="utf-8").read().splitlines()
    out = [ln for ln in lines if ln.split()[:1] != ["PX"]]
    return ParFile.parse("\n".join(out + ([px_line] if px_line else [])) + "\n", "d.par"), out


def _dist_kpc(lines):
    return next(float(ln.split()[1]) for ln in lines if ln.split()[:1] == ["DIST_KPC"])


def test_parallax_then_dist_kpc():
    par, lines = _par("PX 6.37")
    want_px = (6.37 * u.mas).to(u.m, equivalencies=u.parallax()).value
    assert distance_m(par) == pytest.approx(want_px, rel=1e-12, abs=0.0)
    par, lines = _par("PX 0")
    assert distance_m(par) == pytest.approx((_dist_kpc(lines) * u.kpc).to_value(u.m),
                                             rel=1e-12, abs=0.0)


def test_neither_is_infinite():
    par, lines = _par(None)
    text = "\n".join(ln for ln in lines if ln.split()[:1] != ["DIST_KPC"]) + "\n"
    assert distance_m(ParFile.parse(text, "d.par")) == math.inf


def test_the_timings_inverse_distance_follows_the_same_order():
    # reference: astropy's kpc and parallax equivalency, as above; the timing's 1/D is PX / kpc
    # (a negative fitted PX kept as it is), else 1 / DIST_KPC, else 0 (no curvature)
    from ephemeris.par_astrometry import inverse_distance_per_m

    par, lines = _par("PX 6.37")
    want = 1.0 / (6.37 * u.mas).to_value(u.m, equivalencies=u.parallax())
    assert inverse_distance_per_m(par) == pytest.approx(want, rel=1e-12, abs=0.0)
    par, _ = _par("PX -0.5")
    assert inverse_distance_per_m(par) == pytest.approx(-0.5 / (1.0 * u.kpc).to_value(u.m),
                                                        rel=1e-12, abs=0.0)
    par, lines = _par("PX 0")
    want = 1.0 / (_dist_kpc(lines) * u.kpc).to_value(u.m)
    assert inverse_distance_per_m(par) == pytest.approx(want, rel=1e-12, abs=0.0)
    text = "\n".join(ln for ln in lines if ln.split()[:1] != ["DIST_KPC"]) + "\n"
    assert inverse_distance_per_m(ParFile.parse(text, "d.par")) == 0.0
