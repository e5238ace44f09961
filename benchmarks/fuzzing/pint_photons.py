"""PINT's pulse phase of photons at given barycentric (TDB) or geocentric times: the oracle of
`xnav phases` and `xnav template` (benchmarks/fuzzing/phases.py, template.py), and the real
NICER event file they are fuzzed on, cut to a few hundred rows.

PINT (offline: DE421, no BIPM or clock files, as `sim.ground.par_pint`) is given TOAs at the
barycentre ("@") in TDB for TIMEREF SOLARSYSTEM events, at the geocentre for GEOCENTRIC ones,
infinite frequency, and asked for the absolute phase (`model.phase(toas, abs_phase=True)`, from
the par's TZR reference), as its `photonphase` does.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from astropy.io import fits

from benchmarks.fuzzing.fitsmut import events_with_gti_around

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT / "tests/data/real"
NICER_EVT = REAL / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
NICER_PAR = REAL / "PSR_J0218+4232.par"
# ours against PINT: the par class's tolerance (1e-5 cycles, 23 ns at J0218's 430 Hz)
PHASE_TOL_CYCLES = 1e-5


def nicer_cut(n_rows: int) -> bytes:
    """The real NICER file of J0218+4232 (barycentred, TDB), its first `n_rows` events with every
    column, and the GTIs around them: bytes of a FITS file."""
    with fits.open(NICER_EVT, memmap=False) as src:
        return events_with_gti_around(src, src["EVENTS"].data[:n_rows].copy())


def pint_model_of(par_text: str):
    from sim.ground.par_pint import pint_model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pint_model(par_text)


def pint_phases(model, times, obs: str = "@"):
    """(int cycles, fraction in [-0.5, 0.5)) of PINT's absolute phase of photons at `times` (an
    astropy Time, two doubles, in its scale: TDB at the barycentre), observed at `obs`."""
    from pint.toa import get_TOAs_array

    # away from the barycentre PINT adds the planets' Shapiro delays when the par asks
    # (PLANET_SHAPIRO Y), and needs their positions in the TOAs for it
    planets = obs != "@" and bool(getattr(model, "PLANET_SHAPIRO", None)
                                  and model.PLANET_SHAPIRO.value)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        toas = get_TOAs_array(times, obs=obs, scale=times.scale if obs == "@" else None,
                              ephem="de421", include_bipm=False, planets=planets)
        ph = model.phase(toas, abs_phase=True)
    return (np.asarray(ph.int.value, np.float64).astype(np.int64),
            np.asarray(ph.frac.value, np.float64))


def wrapped(d):
    """A phase difference in cycles wrapped to [-0.5, 0.5)."""
    return (np.asarray(d, np.float64) + 0.5) % 1.0 - 0.5


def par_text() -> str:
    return NICER_PAR.read_text()
