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

import contextlib
import contextvars
import re

from ephemeris.errors import InputError


class ParFileError(InputError):
    """A .par file (or text) that cannot be used: says which file, line, field and why."""

    def __init__(self, source: str, line: int | None, key: str | None, reason: str):
        self.source, self.line, self.key, self.reason = source, line, key, reason
        where = source if line is None else f"{source}, line {line}"
        # a 10 MB token as a key must not become a 10 MB "one-line" error
        shown = key if key is None or len(key) <= 40 else key[:40] + f"... ({len(key)} chars)"
        what = f"field {shown}: " if key else ""
        reason = reason if len(reason) <= 400 else reason[:400] + " ..."
        super().__init__(f"{where}: {what}{reason}")


MAX_SPIN_DERIVATIVE = 12          # F0..F12

# Plausibility limits of the reader: epochs MJD 15020 (1900) .. 85000 (2091), spin up to 2 kHz
# (the fastest known pulsar spins at 716 Hz) and |F1| up to 1e-7 Hz/s. |F1| of the population:
# rotation-powered pulsars (ATNF catalogue) reach 3.7e-10 Hz/s (the Crab); accreting pulsars
# spin up faster, the ultraluminous X-ray pulsars by up to ~1e-9 Hz/s (NGC 300 ULX-1: P 31.6 s,
# Pdot -5.6e-7 s/s, Carpano et al. 2018, F1 = 5.6e-10 Hz/s; NGC 5907 ULX-1 similar), and a fit
# over a short X-ray observation can absorb more; 1e-7 Hz/s is ~100 times the largest. Every
# limit can be moved by name (`overridden_limits`, `xnav ... --par-limit NAME=LOW:HIGH`).
MJD_RANGE = (15020.0, 85000.0)
MAX_F0_HZ = 2000.0
MAX_ABS_F1_HZ_S = 1e-7

MODELLED = frozenset("""
    PSR RAJ DECJ PMRA PMDEC ELONG ELAT PMELONG PMELAT ECL PX POSEPOCH
    PEPOCH PHOFF UNITS
    BINARY PB PBDOT A1 A1DOT TASC EPS1 EPS2 EPS1DOT EPS2DOT T0 ECC EDOT OM OMDOT
    GAMMA M2 SINI DR DTH A0 B0 H3 H4 STIGMA NHARMS KIN KOM K96 ORBWAVE_OM ORBWAVE_EPOCH
    WAVE_OM WAVEEPOCH
    TZRMJD TZRSITE TZRFRQ
""".split())
CATALOGUE = frozenset("XFLUX XPULSEDFRAC XDUTY XWIDTH_MS POSERR_MAS TYPE SIGMAZ DIST_KPC".split())

# Aliases (TEMPO/TEMPO2/PINT spellings) -> the name used here.
ALIASES = {"E": "ECC", "XDOT": "A1DOT", "PSRJ": "PSR", "PSRB": "PSR", "LAMBDA": "ELONG",
           "BETA": "ELAT", "PMLAMBDA": "PMELONG", "PMBETA": "PMELAT", "STIG": "STIGMA",
           "VARSIGMA": "STIGMA", "ORBWAVEC": "ORBWAVEC0", "ORBWAVES": "ORBWAVES0"}

MODELLED_PATTERNS = (
    (re.compile(r"^F(\d+)$"), "spin frequency derivative"),
    (re.compile(r"^FB(\d+)$"), "orbital frequency derivative"),
    (re.compile(r"^GL(EP|PH|F0|F1|F2|F0D|TD)_(\d+)$"), "glitch term"),
    (re.compile(r"^WAVE(\d+)$"), "harmonic (WAVE) whitening term"),
    (re.compile(r"^ORBWAVE[CS](\d+)$"), "orbital-phase Fourier (ORBWAVE) term"),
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
    "EPHVER": "TEMPO2 convention tag; the time scale is read from UNITS (TCB is converted)",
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
    "ORBWAVE": "not an ORBWAVE term (ORBWAVE_OM, ORBWAVE_EPOCH, ORBWAVECn, ORBWAVESn)",
    "PW": "piecewise spin-down (PW*) is not modelled",
    "IFUNC": "interpolated phase function (IFUNC*) is not modelled",
    "SIFUNC": "interpolated phase function (IFUNC*) is not modelled",
    "WX": "WaveX sinusoids (WXFREQ/WXSIN/WXCOS) are not modelled",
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
# Refused terms that PINT writes with a zero value (`A1DOT2 0.0` in its DD-family output): zero is
# the same as absent, so a zero line is kept verbatim and listed as ignored; any other value is
# refused.
ZERO_IS_ABSENT = frozenset("A1DOT2 OM2DOT XOMDOT XPBDOT LNEDOT PMRV RV".split())
_ZERO_RE = re.compile(r"^[+-]?(0+\.?0*|\.0+)([eEdD][+-]?\d+)?$")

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


def classify_line(key: str, tokens) -> tuple[str, str]:
    """`classify`, but a zero-valued `ZERO_IS_ABSENT` key (its line's tokens) is irrelevant."""
    kind, why = classify(key)
    if kind == "refused" and key in ZERO_IS_ABSENT and len(tokens) >= 2 and _ZERO_RE.match(
            tokens[1]):
        return "irrelevant", f"zero, the same as absent ({why} when non-zero)"
    return kind, why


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
            rows.append((lineno, key, *classify_line(key, tokens)))
    return rows


# ---- plausibility limits per key ------------------------------------------------------------
# A value outside these is a corrupted file, not a new pulsar: each bound comes from physics or
# from the known pulsar population (with a wide margin), and the refusal names the field and the
# bound. key -> (low, high, high_open, why); both ends inclusive unless high_open.
_KEPLER_A1_LT_S = 2.0e4     # a sin i of a 50-yr orbit about 20 Msun (Kepler's third law): 1.8e4
PLAUSIBLE = {
    # Orbits. Shortest known binary-pulsar period: 75 min (PSR J1653-0158, 0.052 d); 1e-3 d
    # (86 s) is below any orbit outside two touching neutron stars. Longest: PSR J2032+4127's
    # ~50 yr; 1e6 d is 2700 yr.
    "PB": (1e-3, 1e6, False, "orbital period (days): shortest known binary pulsar 0.052 d, "
                             "longest ~50 yr"),
    "FB0": (1.0 / (1e6 * 86400.0), 1.0 / (1e-3 * 86400.0), False,
            "orbital frequency (Hz): 1/PB for PB in [1e-3, 1e6] days"),
    # a sin i / c is positive by definition; the widest pulsar orbits (B1259-63: 1296 lt-s;
    # J2032+4127) are below the a sin i of a 50-yr orbit about 20 Msun, 1.8e4 lt-s.
    "A1": (0.0, _KEPLER_A1_LT_S, False, "projected semi-major axis (lt-s): a 50-yr orbit about "
                                       "20 Msun has 1.8e4 lt-s"),
    "ECC": (0.0, 1.0, True, "eccentricity of a bound orbit"),
    "EPS1": (-1.0, 1.0, True, "Laplace-Lagrange parameter e sin(om) of a bound orbit"),
    "EPS2": (-1.0, 1.0, True, "Laplace-Lagrange parameter e cos(om) of a bound orbit"),
    "SINI": (0.0, 1.0, False, "sine of the inclination"),
    "STIGMA": (0.0, 1.0, True, "orthometric ratio sin i / (1 + |cos i|) (Freire & Wex 2010)"),
    # Companion masses: the heaviest known pulsar companions are Be/O stars of 10-30 Msun.
    "M2": (0.0, 100.0, False, "companion mass (Msun): heaviest known pulsar companions ~30 Msun"),
    # H3 = T_sun M2 stigma^3 <= 4.9e-6 s x 100 Msun; H4 = H3 stigma <= H3.
    "H3": (0.0, 1e-3, False, "orthometric Shapiro amplitude (s): T_sun M2 stigma^3 with M2 <= "
                             "100 Msun"),
    "H4": (0.0, 1e-3, False, "orthometric Shapiro amplitude (s): H3 stigma with M2 <= 100 Msun"),
    # The series of Freire & Wex eq. 19 converges as stigma^k; PINT's default is 7 harmonics.
    "NHARMS": (1.0, 100.0, False, "number of Shapiro harmonics (a small positive integer)"),
    # Einstein delay: 4.3 ms for B1913+16, the largest measured; aberration terms are smaller.
    "GAMMA": (-1.0, 1.0, False, "Einstein delay amplitude (s): largest measured 4.3e-3 s"),
    "A0": (-1.0, 1.0, False, "aberration delay (s): measured values are microseconds"),
    "B0": (-1.0, 1.0, False, "aberration delay (s): measured values are microseconds"),
    "DR": (-1.0, 1.0, False, "relativistic deformation (dimensionless, ~1e-6 measured)"),
    "DTH": (-1.0, 1.0, False, "relativistic deformation (dimensionless, ~1e-6 measured)"),
    # ORBWAVE (PINT): Fourier terms of the orbital phase wander of a black widow or redback,
    # fitted over months to years; a base frequency above 1e-3 rad/s (a 100 min period) or an
    # amplitude of a whole orbit is no such fit.
    "ORBWAVE_OM": (0.0, 1e-3, False, "ORBWAVE base angular frequency (rad/s): wander over "
                                     "months to years"),
    # Largest measured periastron advance: 25 deg/yr (PSR J1757-1854, 16.9 for J0737-3039A).
    "OMDOT": (-1e3, 1e3, False, "periastron advance (deg/yr): largest measured 25 deg/yr"),
    # An angle: beyond 1e6 deg a float64 keeps less than 1e-10 deg of it (OM = 1e20 was read
    # and phased thousands of cycles away from PINT's extended precision).
    "OM": (-1e6, 1e6, False, "longitude of periastron (deg): an angle, 0-360 in practice"),
    # Secular rates, raw (TEMPO's 1e-12 units above 1e-7): measured |PBDOT| up to ~1e-10 s/s
    # (spider binaries), |A1DOT| ~1e-12 lt-s/s, |EDOT| ~1e-13 /s; 1e6 x 1e-12 = 1e-6 is far above.
    "PBDOT": (-1e6, 1e6, False, "orbital period derivative (s/s, or TEMPO's 1e-12 s/s above "
                                "1e-7): measured up to ~1e-10 s/s"),
    "A1DOT": (-1e6, 1e6, False, "a sin i rate (lt-s/s, or TEMPO's 1e-12 above 1e-7): measured "
                                "~1e-12 lt-s/s"),
    "EDOT": (-1e6, 1e6, False, "eccentricity rate (1/s, or TEMPO's 1e-12 above 1e-7): "
                               "measured ~1e-13 /s"),
}
# Glitches: the largest glitches have dF/F ~ 1e-5 (PSR J1718-3718 3.3e-5, magnetars ~1e-4);
# |GLF0|, |GLF0D| <= 1e-2 F0 is far above. |GLF1| has the spin-down bound of F1. Recoveries last
# days to years (GLTD > 0; 1e5 d = 270 yr above). A glitch's phase step is a fraction of a turn.
GLITCH_REL_F0 = 1e-2
# WAVE terms fit timing noise as a delay (s): the noisiest young pulsars wander by well under
# 10 s over decades; 1e3 s (17 min) is far above and keeps F0 x amplitude a few 1e6 cycles.
MAX_WAVE_AMPLITUDE_S = 1e3
GLITCH_LIMITS = {
    "GLF1": (-MAX_ABS_F1_HZ_S, MAX_ABS_F1_HZ_S, "glitch spin-down step (Hz/s), the F1 bound"),
    "GLF2": (-1e-16, 1e-16, "glitch F2 step (Hz/s^2): measured |F2| are below 1e-18"),
    "GLTD": (0.0, 1e5, "glitch recovery time (days): days to years measured"),
    "GLPH": (-1e3, 1e3, "glitch phase step (cycles): a fraction of a turn measured"),
}


# Every limit by name (what `--par-limit NAME=LOW:HIGH` moves): the PLAUSIBLE keys, the spin
# (F0, F1), the epochs (MJD), the WAVE amplitudes (WAVE, s), the glitch terms (GLF1, GLF2, GLTD,
# GLPH; GLF0 is |GLF0| and |GLF0D| over F0). name -> (low, high, why).
def _default_limits() -> dict:
    limits = {key: (low, high, why) for key, (low, high, _, why) in PLAUSIBLE.items()}
    limits.update({name: value for name, value in GLITCH_LIMITS.items()})
    limits.update({
        "F0": (0.0, MAX_F0_HZ, "spin frequency (Hz): the fastest known pulsar spins at 716 Hz"),
        "F1": (-MAX_ABS_F1_HZ_S, MAX_ABS_F1_HZ_S,
               "spin frequency derivative (Hz/s): the Crab's -3.7e-10, accreting pulsars up to "
               "~1e-9"),
        "MJD": (MJD_RANGE[0], MJD_RANGE[1], "epoch (MJD): 1900 .. 2091"),
        "WAVE": (-MAX_WAVE_AMPLITUDE_S, MAX_WAVE_AMPLITUDE_S,
                 "WAVE amplitude (s): a timing-noise delay of a pulsar is seconds at most"),
        "GLF0": (0.0, GLITCH_REL_F0, "|GLF0| and |GLF0D| over F0: the largest glitches have "
                                     "dF/F ~ 1e-5"),
        "ORBWAVE": (-1.0, 1.0, "ORBWAVE amplitude (orbits): an orbital-phase wander of a "
                               "fraction of an orbit"),
    })
    return limits


LIMITS = _default_limits()
_OVERRIDES: contextvars.ContextVar = contextvars.ContextVar("par_limit_overrides", default={})


@contextlib.contextmanager
def overridden_limits(overrides: dict):
    """Within the block, the named limits are replaced: {name: (low, high)}, either end None to
    keep the default. For a file whose values are real but beyond the population the limits
    were set from (a new kind of pulsar), by name and for one command."""
    unknown = sorted(set(overrides) - set(LIMITS))
    if unknown:
        raise KeyError(f"unknown limit {unknown[0]!r} (known: {', '.join(sorted(LIMITS))})")
    token = _OVERRIDES.set({**_OVERRIDES.get(), **overrides})
    try:
        yield
    finally:
        _OVERRIDES.reset(token)


def limit(name: str) -> tuple[float, float, str]:
    """(low, high, why) of a named limit, with any override in force."""
    low, high, why = LIMITS[name]
    new = _OVERRIDES.get().get(name)
    if new is not None:
        low = low if new[0] is None else new[0]
        high = high if new[1] is None else new[1]
        why = f"{why}; limit overridden"
    return low, high, why


def _outside(name: str, value: float, high_open: bool = False) -> str | None:
    low, high, why = limit(name)
    above = value >= high if high_open else value > high
    if value < low or above or value != value:
        return (f"{value!r} outside [{low:g}, {high:g}{')' if high_open else ']'}: {why} "
                f"(--par-limit {name}=LOW:HIGH if the value is real)")
    return None


def plausibility_violation(key: str, value: float, f0_hz: float | None = None) -> str | None:
    """Why `value` is not a value `key` can have (physics or the known population), or None."""
    if key in PLAUSIBLE:
        why = _outside(key, value, PLAUSIBLE[key][2])
        if why is None and key == "NHARMS" and value != int(value):
            return f"{value!r} is not an integer: {PLAUSIBLE[key][3]}"
        return why
    if key.startswith("ORBWAVE") and key[8:].isdigit():
        return _outside("ORBWAVE", value)
    name, _, index = key.partition("_")
    if index and name in GLITCH_LIMITS:
        return _outside(name, value)
    if index and name in ("GLF0", "GLF0D") and f0_hz is not None:
        low, high, why = limit("GLF0")
        if abs(value) > high * f0_hz:
            return (f"|{name}| = {abs(value):g} Hz above {high:g} F0 = {high * f0_hz:g} Hz "
                    f"({why}; --par-limit GLF0=0:RATIO if real)")
    return None
