"""A TCB .par file (UNITS TCB, TEMPO2's default) converted to TDB as PINT converts it.

PINT's `pint.models.tcb_conversion.convert_tcb_tdb` (what `get_model(..., allow_tcb=True)` and
its `tcb2tdb` script do): with K = 1 + L_B' (IFTE_KM1 = 1.55051979176e-8, Irwin & Fukushima
1999, TEMPO2's constant) and MJD0 = 43144.0003725,

    x_TDB = x_TCB K^n             n from the quantity's dimension: a frequency (F0, FB0, DM, PX,
                                  proper motions, OMDOT, EDOT, ...) n = 1, F1 n = 2, Fk n = k + 1;
                                  a time (A1, PB, GAMMA, M2, H3, GLTD, ...) n = -1; angles and
                                  dimensionless ratios (ECC, EPS1, SINI, PBDOT, A1DOT) n = 0
    t_TDB = (t_TCB - MJD0) / K + MJD0   for the epochs PEPOCH, POSEPOCH, T0, TASC, GLEP_n,
                                  DMEPOCH

and, as PINT, TZRMJD (an observatory's is a UTC arrival time), START/FINISH, the WAVE terms
(WAVE_OM, WAVEEPOCH, WAVEn) and the per-backend noise and JUMP lines are left as they are.
The exponents are PINT's (`effective_dimensionality` of each parameter, read off PINT 1.1.8).
Uncertainties are scaled with their values. Like PINT's, the conversion is first-order: the
model should be refitted in TDB for the best timing, but the phase it gives is PINT's.
A modelled key without a rule here is refused by name rather than left in TCB.
"""

from __future__ import annotations

import re
from dataclasses import replace
from decimal import Decimal, localcontext

from ephemeris.par_keys import ParFileError, canonical, classify

IFTE_KM1 = Decimal("1.55051979176e-8")
IFTE_MJD0 = Decimal("43144.0003725")

# key -> n (x_TDB = x_TCB K^n); PINT's effective dimensionality with the sign changed
_SCALE = {
    "PX": 1, "PMRA": 1, "PMDEC": 1, "PMELONG": 1, "PMELAT": 1,
    "PB": -1, "A1": -1, "GAMMA": -1, "M2": -1, "H3": -1, "H4": -1, "A0": -1, "B0": -1,
    "PBDOT": 0, "A1DOT": 0, "ECC": 0, "EPS1": 0, "EPS2": 0, "OM": 0, "SINI": 0, "DR": 0,
    "DTH": 0, "STIGMA": 0, "PHOFF": 0, "KIN": 0, "KOM": 0, "ELONG": 0, "ELAT": 0,
    "OMDOT": 1, "EDOT": 1, "EPS1DOT": 1, "EPS2DOT": 1, "DM": 1,
    "NHARMS": 0,
}
_SCALE_PATTERNS = (
    (re.compile(r"^F(\d+)$"), lambda k: k + 1),
    (re.compile(r"^FB(\d+)$"), lambda k: k + 1),
    (re.compile(r"^DM(\d+)$"), lambda k: k + 1),
    (re.compile(r"^GL(PH)_\d+$"), lambda _: 0),
    (re.compile(r"^GL(F0|F0D)_\d+$"), lambda _: 1),
    (re.compile(r"^GL(F1)_\d+$"), lambda _: 2),
    (re.compile(r"^GL(F2)_\d+$"), lambda _: 3),
    (re.compile(r"^GL(TD)_\d+$"), lambda _: -1),
)
_EPOCHS = re.compile(r"^(PEPOCH|POSEPOCH|T0|TASC|DMEPOCH|GLEP_\d+)$")
# numeric keys PINT leaves in TCB (see the module docstring), and this project's catalogue
_UNCONVERTED = re.compile(r"^(PSR|K96|TZRMJD|TZRFRQ|START|FINISH|WAVE_OM|WAVEEPOCH|WAVE\d+|"
                          r"XFLUX|XPULSEDFRAC|XDUTY|XWIDTH_MS|POSERR_MAS|SIGMAZ|DIST_KPC)$")
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


def scale_power(key: str):
    """n of x_TDB = x_TCB K^n, 'epoch' for an epoch, None for a key left as it is."""
    if key in _SCALE:
        return _SCALE[key]
    for pattern, power in _SCALE_PATTERNS:
        m = pattern.match(key)
        if m:
            return power(int(m.group(1)) if m.group(1).isdigit() else 0)
    if _EPOCHS.match(key):
        return "epoch"
    return None


def _convert_text(text: str, power) -> str:
    value = Decimal(text.replace("D", "E").replace("d", "e"))
    k = 1 + IFTE_KM1
    if power == "epoch":
        return str((value - IFTE_MJD0) / k + IFTE_MJD0)
    return str(value * k ** power) if power else text


def _convert_uncertainty(text, power):
    if text is None or power in (None, 0):
        return text
    k = 1 + IFTE_KM1
    value = Decimal(text.replace("D", "E").replace("d", "e"))
    return str(value / k if power == "epoch" else value * k ** power)


def tcb_to_tdb(par):
    """A copy of a UNITS TCB `ParFile` in TDB (see module); the file's own values otherwise."""
    out = par.copy()
    with localcontext() as ctx:
        ctx.prec = 40
        for key, e in par.entries.items():
            power = scale_power(key)
            if power is None:
                if (classify(key)[0] == "modelled" and _NUMBER.match(e.value)
                        and not _UNCONVERTED.match(key)):
                    raise ParFileError(par.source, e.line, key, "UNITS TCB: no TCB-to-TDB rule "
                                       "for this field (convert the file to TDB first)")
                continue
            out.entries[key] = replace(e, value=_convert_text(e.value, power),
                                       uncertainty=_convert_uncertainty(e.uncertainty, power))
        extra = []
        for line in par.extra_lines:
            body, hash_, comment = line.partition("#")
            tokens = body.split()
            power = scale_power(canonical(tokens[0])) if tokens else None
            if power is not None and len(tokens) >= 2:
                tokens[1] = _convert_text(tokens[1], power)
                line = " ".join(tokens) + (f"  #{comment}" if hash_ else "")
            extra.append(line)
    out.extra_lines = tuple(extra)
    units = par.entry("UNITS")
    out.entries["UNITS"] = replace(units, value="TDB")
    out.header = par.header + ("converted from UNITS TCB to TDB as PINT's convert_tcb_tdb does "
                               "(IFTE_K = 1 + 1.55051979176e-8; TZRMJD, START, FINISH and WAVE "
                               "terms unconverted)",)
    return out
