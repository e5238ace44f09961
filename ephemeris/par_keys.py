"""What each .par key means to this project: modelled, irrelevant at infinite frequency, or refused.

The timing model evaluates the pulse phase at SSB TDB times for X-ray photons (infinite radio
frequency), and astrometry is applied by the flight barycentring. So every key of a .par file
falls in exactly one class:

- ``modelled``: enters the phase or the pulsar's direction/distance (`MODELLED`, patterns);
- ``catalogue``: this project's X-ray/navigation fields (`CATALOGUE`);
- ``irrelevant``: has no effect on the SSB phase at infinite frequency (dispersion and other
  frequency-dependent delays, per-backend JUMPs, noise models, fit bookkeeping); read and kept;
- ``refused``: would move the phase but is not modelled; the reader raises `ParFileError` naming
  the file, line and key. Keys nobody listed are refused too: nothing is silently dropped.

`classify(key)` returns (class, reason).
"""

from __future__ import annotations

import re

from ephemeris.errors import InputError


class ParFileError(InputError):
    """A .par file (or text) that cannot be used: says which file, line, field and why."""

    def __init__(self, source: str, line: int | None, key: str | None, reason: str):
        self.source, self.line, self.key, self.reason = source, line, key, reason
        where = source if line is None else f"{source}, line {line}"
        what = f"field {key}: " if key else ""
        super().__init__(f"{where}: {what}{reason}")


MAX_SPIN_DERIVATIVE = 12          # F0..F12

# Plausibility limits of the reader: epochs MJD 15020 (1900) .. 85000 (2091), spin up to 2 kHz
# (the fastest known pulsar spins at 716 Hz) and |F1| up to 1e-8 Hz/s (the largest known
# spin-down rates are a few 1e-10 Hz/s)
MJD_RANGE = (15020.0, 85000.0)
MAX_F0_HZ = 2000.0
MAX_ABS_F1_HZ_S = 1e-8

MODELLED = frozenset("""
    PSR RAJ DECJ PMRA PMDEC ELONG ELAT PMELONG PMELAT ECL PX POSEPOCH
    PEPOCH PHOFF UNITS
    BINARY PB PBDOT A1 A1DOT TASC EPS1 EPS2 EPS1DOT EPS2DOT T0 ECC EDOT OM OMDOT
    GAMMA M2 SINI DR DTH A0 B0 H3 H4 STIGMA NHARMS
    WAVE_OM WAVEEPOCH
    TZRMJD TZRSITE TZRFRQ
""".split())
CATALOGUE = frozenset("XFLUX XPULSEDFRAC XDUTY XWIDTH_MS POSERR_MAS TYPE SIGMAZ DIST_KPC".split())

# Aliases (TEMPO/TEMPO2/PINT spellings) -> the name used here.
ALIASES = {"E": "ECC", "XDOT": "A1DOT", "PSRJ": "PSR", "PSRB": "PSR", "LAMBDA": "ELONG",
           "BETA": "ELAT", "PMLAMBDA": "PMELONG", "PMBETA": "PMELAT", "STIG": "STIGMA",
           "VARSIGMA": "STIGMA"}

MODELLED_PATTERNS = (
    (re.compile(r"^F(\d+)$"), "spin frequency derivative"),
    (re.compile(r"^FB(\d+)$"), "orbital frequency derivative"),
    (re.compile(r"^GL(EP|PH|F0|F1|F2|F0D|TD)_(\d+)$"), "glitch term"),
    (re.compile(r"^WAVE(\d+)$"), "harmonic (WAVE) whitening term"),
)

_FREQ = "frequency-dependent delay, zero at infinite frequency"
IRRELEVANT = {
    "DM": _FREQ, "DMEPOCH": _FREQ, "DMX": _FREQ, "DMJUMP": _FREQ, "DMDATA": "fit control",
    "DMEFAC": "noise model", "DMEQUAD": "noise model", "DMMODEL": _FREQ,
    "NE_SW": _FREQ, "SWM": _FREQ, "SWP": _FREQ, "SOLARN0": _FREQ, "NE1AU": _FREQ,
    "CM": _FREQ, "CMEPOCH": _FREQ, "TNCHROMIDX": _FREQ,
    "JUMP": "per-backend offset of radio TOAs, not of the pulsar's phase",
    "EFAC": "noise model", "EQUAD": "noise model", "ECORR": "noise model",
    "T2EFAC": "noise model", "T2EQUAD": "noise model", "T2ECORR": "noise model",
    "RNAMP": "noise model", "RNIDX": "noise model",
    "MODE": "fit control", "NITS": "fit control", "IBOOT": "fit control",
    "CHI2": "fit statistics", "CHI2R": "fit statistics", "NTOA": "fit statistics",
    "TRES": "fit statistics", "DMRES": "fit statistics", "START": "span of the fitted TOAs",
    "FINISH": "span of the fitted TOAs", "TRACK": "fit control", "INFO": "fit control",
    "CLK": "observatory clock chain of radio TOAs",
    "CLOCK": "observatory clock chain of radio TOAs",
    "EPHEM": "ephemeris of the fit; this project barycentres with DE421",
    "TIMEEPH": "TT-TDB model of topocentric TOAs; the model is evaluated in TDB",
    "T2CMETHOD": "terrestrial-to-celestial method of topocentric TOAs",
    "DILATEFREQ": "fit option", "NPRNT": "fit output option",
    "RM": "rotation measure (radio polarisation)",
    "EPHVER": "TEMPO2 convention tag; the time scale is read from UNITS (TCB is refused)",
    "PLANET_SHAPIRO": "barycentring option (the flight barycentring has the Sun's term only)",
    "CORRECT_TROPOSPHERE": "radio-observatory delay", "SWEPOCH": _FREQ, "FDJUMPLOG": _FREQ,
}
IRRELEVANT_PATTERNS = (
    (re.compile(r"^DM\d+$"), _FREQ),
    (re.compile(r"^DMX(_|R1_|R2_|EP_|F1_|F2_)\d+$"), _FREQ),
    (re.compile(r"^DMWX\w*$"), _FREQ),
    (re.compile(r"^CM\d+$"), _FREQ),
    (re.compile(r"^CMX\w*$"), _FREQ),
    (re.compile(r"^CMWX\w*$"), _FREQ),
    (re.compile(r"^FD\d+$"), _FREQ),
    (re.compile(r"^FD\d+JUMP\w*$"), _FREQ),
    (re.compile(r"^FDJUMP\w*$"), _FREQ),
    (re.compile(r"^NE_SW\d+$"), _FREQ),
    (re.compile(r"^SWX\w*$"), _FREQ),
    (re.compile(r"^TN\w+$"), "noise model"),
    (re.compile(r"^PLANET_SHAPIRO\w*$"), "barycentring option"),
)
# Frequency-dependent terms: irrelevant for photons, but they move a radio TZR reference TOA.
FREQUENCY_DEPENDENT_PATTERNS = (
    re.compile(r"^(DM|DMX|DMJUMP|DMMODEL|NE_SW|SWM|SWP|SOLARN0|NE1AU|CM|TNCHROMIDX)$"),
    re.compile(r"^(DM\d+|DMX(_|R1_|R2_)\d+|DMWX\w*|CM\d+|CMX\w*|CMWX\w*|FD\d+|FD\d+JUMP\w*|"
               r"FDJUMP\w*|NE_SW\d+|SWX\w*)$"),
)

_REFUSED = {
    "ORBWAVE": "orbital WAVE terms (ORBWAVE*) are not modelled",
    "PW": "piecewise spin-down (PW*) is not modelled",
    "IFUNC": "interpolated phase function (IFUNC*) is not modelled",
    "SIFUNC": "interpolated phase function (IFUNC*) is not modelled",
    "WX": "WaveX sinusoids (WXFREQ/WXSIN/WXCOS) are not modelled",
    "KIN": "DDK orbit orientation is not modelled (binary model DDK is refused)",
    "KOM": "DDK orbit orientation is not modelled (binary model DDK is refused)",
    "K96": "DDK proper-motion terms are not modelled (binary model DDK is refused)",
    "SHAPMAX": "DDS Shapiro parameter is not modelled (binary model DDS is refused)",
    "MTOT": "DDGR total mass is not modelled (binary model DDGR is refused)",
    "A1DOT2": "second derivative of A1 is not modelled",
    "XPBDOT": "excess PBDOT is used only by the DDGR model (not supported); give the total as "
              "PBDOT",
    "OM2DOT": "second derivative of OM is not modelled",
    "XOMDOT": "excess periastron advance is not modelled",
    "LNEDOT": "ELL1k eccentricity growth is not modelled",
    "PMRV": "radial proper motion is not modelled",
    "RV": "radial velocity is not modelled",
    "P0": "spin period given instead of F0: write it as F0",
    "P1": "spin period derivative given instead of F1: write it as F1",
    "PHASEJUMP": "phase jumps are not modelled",
}
_REFUSED_PATTERNS = (
    (re.compile(r"^ORBWAVE\w*$"), _REFUSED["ORBWAVE"]),
    (re.compile(r"^PW\w+$"), _REFUSED["PW"]),
    (re.compile(r"^S?IFUNC\w*$"), _REFUSED["IFUNC"]),
    (re.compile(r"^WX(FREQ|SIN|COS|EPOCH)\w*$"), _REFUSED["WX"]),
    (re.compile(r"^TRANSIENT\w*$|^EXP(EP|PH|TAU|IDX)\w*$|^CHROMGAUSS\w*$"),
     "transient (exponential-dip / Gaussian) events are not modelled"),
)


def canonical(key: str) -> str:
    key = key.upper()
    return ALIASES.get(key, key)


def classify(key: str) -> tuple[str, str]:
    """('modelled' | 'catalogue' | 'irrelevant' | 'refused', reason) for a canonical key."""
    if key in MODELLED:
        return "modelled", ""
    if key in CATALOGUE:
        return "catalogue", "X-ray/navigation catalogue field"
    for pattern, what in MODELLED_PATTERNS:
        m = pattern.match(key)
        if m:
            if what.startswith("spin") and int(m.group(1)) > MAX_SPIN_DERIVATIVE:
                return "refused", f"spin derivatives above F{MAX_SPIN_DERIVATIVE} are not modelled"
            return "modelled", what
    if key in IRRELEVANT:
        return "irrelevant", IRRELEVANT[key]
    for pattern, why in IRRELEVANT_PATTERNS:
        if pattern.match(key):
            return "irrelevant", why
    if key in _REFUSED:
        return "refused", _REFUSED[key]
    for pattern, why in _REFUSED_PATTERNS:
        if pattern.match(key):
            return "refused", why
    return "refused", "unknown key: not modelled, and refused rather than silently ignored"


def is_frequency_dependent(key: str) -> bool:
    return any(p.match(key) for p in FREQUENCY_DEPENDENT_PATTERNS)


def survey(text: str) -> list[tuple[int, str, str, str]]:
    """(line, key, class, reason) for every field line of a .par text (never raises)."""
    rows = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#") or stripped.startswith("C ") or stripped == "C":
            continue
        tokens = raw.partition("#")[0].split()
        if tokens:
            key = canonical(tokens[0])
            rows.append((lineno, key, *classify(key)))
    return rows
