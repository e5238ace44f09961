"""A copy of an OGIP event file with photon phases added, as PINT's `photonphase` writes it.

PINT (`pint/scripts/photonphase.py`, --outfile): the events table gains a column PULSE_PHASE
(format D, the fractional pulse phase in [0, 1)) and, with --absphase, ABS_PHASE (format K, the
integer part of the absolute phase, the cycle nearest the photon: PINT's `phase(...).int`, so
ABS_PHASE + PULSE_PHASE is the absolute phase only when the fraction was >= 0). Rows it did not
phase hold -1 in both. An existing column of that name is overwritten in place. The table keeps
its header and name; the file is written with checksums. Every other HDU is copied unchanged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from astropy.io import fits

from sim.formats import FormatError
from sim.formats.ogip_events import EVENT_EXTNAMES, open_fits

NOT_PHASED = -1          # PINT's value for rows outside its selection
RECFORMAT = {"D": "f8", "K": "i8"}       # numpy's type of a scalar FITS D, K column


def _same_type(column, fmt: str) -> bool:
    """True when an existing column holds the values of FITS type `fmt` unchanged: a scalar of
    that type, unscaled."""
    return (column.format.recformat == RECFORMAT[fmt] and column.bscale in (None, 1)
            and column.bzero in (None, 0) and not column.dim)


def _event_index(path, hdul) -> int:
    for i, hdu in enumerate(hdul):
        if isinstance(hdu, fits.BinTableHDU) and (hdu.name.upper() in EVENT_EXTNAMES or
                                                  str(hdu.header.get("HDUCLAS1", "")).upper()
                                                  == "EVENTS"):
            return i
    raise FormatError(f"{path}: no EVENTS table")


def write_phase_columns(src, out, rows, phase_frac, phase_int=None) -> int:
    """Write `out`: `src` with PULSE_PHASE (and ABS_PHASE if `phase_int` is given) for the
    event-table rows `rows`; every other row -1. Returns the number of rows phased."""
    frac = np.mod(np.asarray(phase_frac, np.float64), 1.0)
    frac[frac >= 1.0] = 0.0                    # -1e-17 mod 1 rounds to 1.0: the phase is 0
    add = {"PULSE_PHASE": (frac, "D", np.float64)}
    if phase_int is not None:
        add["ABS_PHASE"] = (np.asarray(phase_int, np.int64), "K", np.int64)
    with open_fits(str(src), "event file") as hdul:
        i = _event_index(src, hdul)
        table = hdul[i]
        n = table.header["NAXIS2"]
        new_cols, retyped = [], []
        for name, (values, fmt, dtype) in add.items():
            if name in table.columns.names and _same_type(table.columns[name], fmt):
                table.data[name][rows] = values       # PINT: overwrite the phased rows
                continue
            if name in table.columns.names:
                retyped.append(name)
            full = np.full(n, NOT_PHASED, dtype=dtype)
            full[rows] = values
            new_cols.append(fits.Column(name=name, format=fmt, array=full))
        if new_cols:
            kept = [c for c in table.columns if c.name not in retyped]
            hdul[i] = fits.BinTableHDU.from_columns(fits.ColDefs(kept) + fits.ColDefs(new_cols),
                                                    header=table.header, name=table.name)
        hdul.writeto(Path(out), overwrite=True, checksum=True, output_verify="warn")
    return int(np.asarray(rows).size)
