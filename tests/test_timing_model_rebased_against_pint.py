"""A timing model re-expressed at another PEPOCH (what the ground uploads) against PINT's
change_pepoch.

Truth: PINT 1.1.8's `TimingModel.change_pepoch` (independent implementation of the Taylor
re-expansion of F0..Fn) for the new spin terms, and PINT's phase of the ORIGINAL file for the
rebased model's fractional phase (the re-expansion must not move the phase; PHOFF carries the
fraction). Both the F0..F2 path and the F0..F12 path are taken. F2 = 1e-24 Hz/s^2 moves F0 by
3.7e-11 Hz (4e-13 of it) over the 100.3 days, far above the 1e-15 relative asked of F0.
"""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pint")

from ephemeris.parfile import ParFile  # noqa: E402
from ephemeris.timescales import MissionTime  # noqa: E402
from ephemeris.timing_model import TimingModel  # noqa: E402
from sim.ground import par_pint  # noqa: E402

F0_F2 = ("PSR J1000+2000\nRAJ 10:00:00.0\nDECJ +20:00:00.0\nF0 100.123456789\nF1 -1.5e-14\n"
         "F2 1e-24\nPEPOCH 58000\nPOSEPOCH 58000\nUNITS TDB\n")
F0_F12 = (Path(__file__).parent / "data" / "par_probes" / "spin_f3_f12.par").read_text()
NEW_MJD = (58100, 0.3)


@pytest.fixture(scope="module", autouse=True)
def _pint():
    par_pint.setup_pint_offline()


def _pint_rebased(text):
    from astropy.time import Time

    model = par_pint.pint_model(text)
    model.change_pepoch(Time(NEW_MJD[0] + NEW_MJD[1], format="mjd", scale="tdb"))
    return model


@pytest.mark.parametrize("text", [F0_F2, F0_F12], ids=["F0-F2", "F0-F12"])
def test_the_new_spin_terms_are_pints(text):
    ours = TimingModel(ParFile.parse(text)).rebased(MissionTime.from_mjd(*NEW_MJD))
    theirs = _pint_rebased(text)
    n = sum(1 for k in range(13) if f"F{k}" in ParFile.parse(text))
    assert n >= 3
    for k in range(n):
        want = Decimal(str(getattr(theirs, f"F{k}").value))
        got = ours.par.get_decimal(f"F{k}")
        # PINT re-expands in long double (64-bit mantissa): F0, F1 agree to 1e-17 .. 1e-16
        # relative; the higher terms of the F12 file, sums of larger terms that cancel, to
        # 1.7e-14 (F2). A wrong Taylor factor is a relative error of order one.
        tol = Decimal("1e-15") if k < 2 else Decimal("1e-12")
        assert abs(got - want) <= tol * abs(want), (k, got, want)
    pepoch = ours.par.get_decimal("PEPOCH")
    assert abs(pepoch - Decimal("58100.3")) < Decimal("1e-20")


@pytest.mark.parametrize("text", [F0_F2, F0_F12], ids=["F0-F2", "F0-F12"])
def test_the_rebased_phase_is_pints_phase_of_the_original(text):
    ours = TimingModel(ParFile.parse(text)).rebased(MissionTime.from_mjd(*NEW_MJD))
    days = np.linspace(58020.0, 58180.0, 9)
    whole = np.floor(days)
    mjd = (whole.astype(np.int64), days - whole)
    k, f = ours.phase(MissionTime.from_mjd(*mjd))
    kp, fp, f0 = par_pint.pint_phase(text, *mjd)
    d = (np.asarray(k, dtype=np.float64) - kp) + (f - fp)
    assert np.max(np.abs(d - np.rint(d))) / f0 < 1e-9           # 1 ns
