"""TEMPO-style pulsar parameter (.par) files: reader and writer for the fields this project uses.

A line is ``KEY VALUE [FIT] [UNCERTAINTY] [# comment]``; lines starting with ``#`` or ``C `` are
comments. Values are kept as the strings read, so high-precision numbers (F0, epochs) survive a
round trip exactly; typed accessors turn them into floats, Decimals, angles or epochs.

Every key is classified by `ephemeris.par_keys`: modelled (spin F0..F12, glitches, WAVE terms,
astrometry in equatorial or ecliptic coordinates, the ELL1/ELL1H/DD/DDK/BT orbits with PB or
FB0.., ORBWAVE terms, the TZR reference), the project's X-ray/navigation fields (XFLUX,
XPULSEDFRAC, XDUTY, XWIDTH_MS, POSERR_MAS, TYPE, SIGMAZ, DIST_KPC), irrelevant at infinite
frequency (DM*, DMX*, FD*, JUMP, noise and fit-control keys: kept, verbatim where their layout is
not KEY VALUE; a zero-valued A1DOT2, OM2DOT, ... as PINT writes them), or refused: a key that
would move the phase but is not modelled, or that nobody listed, raises `ParFileError`.
A UNITS TCB file is converted to TDB on reading, as PINT converts it (`ephemeris.par_tcb`).
Comment lines before the first field are kept as the header, later ones are dropped.
Units follow TEMPO: epochs are MJD (TDB), PB in days, A1 in light-seconds, OM in degrees,
OMDOT in deg/yr, PMRA (mu_alpha cos delta) and PMDEC in mas/yr, PX in mas; the 1e-12 scaling of
large PBDOT/A1DOT/EDOT values is applied by the timing model.

A malformed file raises `ParFileError` naming the file, line, field and reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from decimal import Decimal, InvalidOperation, localcontext
from pathlib import Path

import numpy as np

from ephemeris.constants import MJD_J2000
from ephemeris.par_astrometry import OBLIQUITY_ARCSEC, equatorial_astrometry
from ephemeris.par_keys import (MAX_ABS_F1_HZ_S, MAX_F0_HZ, MAX_WAVE_AMPLITUDE_S,  # noqa: F401
                                MJD_RANGE, ZERO_IS_ABSENT,
                                ParFileError, canonical, classify, classify_line, limit,
                                plausibility_violation)
from ephemeris.par_tcb import tcb_to_tdb
from ephemeris.text_files import read_utf8_text
from ephemeris.timescales import MissionTime


# Keys whose value must be a number (TEMPO 'D' exponents accepted).
NUMERIC_KEYS = frozenset("""
    F0 F1 F2 F3 PEPOCH POSEPOCH PMRA PMDEC PX DM PHOFF ELONG ELAT PMELONG PMELAT
    PB PBDOT A1 A1DOT TASC EPS1 EPS2 EPS1DOT EPS2DOT T0 ECC EDOT OM OMDOT
    GAMMA M2 SINI DR DTH A0 B0 H3 H4 STIGMA NHARMS WAVE_OM WAVEEPOCH TZRMJD KIN KOM ORBWAVE_OM
    XFLUX XPULSEDFRAC XDUTY XWIDTH_MS POSERR_MAS SIGMAZ DIST_KPC
""".split())
_NUMERIC_PATTERN = re.compile(r"^(F\d+|FB\d+|GL(EP|PH|F0|F1|F2|F0D|TD)_\d+|ORBWAVE[CS]\d+)$")
_WAVE_PATTERN = re.compile(r"^WAVE\d+$")
EPOCH_KEYS = frozenset(("PEPOCH", "POSEPOCH", "TASC", "T0", "WAVEEPOCH", "TZRMJD",
                        "ORBWAVE_EPOCH"))
REQUIRED_KEYS = ("F0", "PEPOCH")
BINARY_REQUIRED = {
    "ELL1": ("A1", "TASC", "EPS1", "EPS2"),
    "ELL1H": ("A1", "TASC", "EPS1", "EPS2", "H3"),
    "DD": ("A1", "T0", "ECC", "OM"),
    "BT": ("A1", "T0"),
    "DDK": ("A1", "T0", "ECC", "OM", "KIN", "KOM"),
}
BINARY_REFUSED: dict = {}
# The model-specific binary keys each model evaluates (ephemeris/binary_models.py,
# binary_ddk.py); PB/PBDOT/FBn/A1/A1DOT/ORBWAVE* are every model's. A model-specific key that the
# par's model does not evaluate would be listed as modelled and have no effect: refused by name,
# as PINT refuses it ("recognized by PINT, but not used in the current timing model"; PINT 1.1.8,
# checked by tests/test_rev23_hostile.py against PINT's own acceptance).
_ELL1_KEYS = ("TASC", "EPS1", "EPS2", "EPS1DOT", "EPS2DOT")
_DD_KEYS = ("T0", "ECC", "EDOT", "OM", "OMDOT", "GAMMA", "M2", "SINI", "DR", "DTH", "A0", "B0")
BINARY_MODEL_KEYS = {
    "ELL1": _ELL1_KEYS + ("M2", "SINI"),
    "ELL1H": _ELL1_KEYS + ("H3", "H4", "STIGMA", "NHARMS"),
    "DD": _DD_KEYS,
    "DDK": _DD_KEYS + ("KIN", "KOM", "K96"),
    "BT": ("T0", "ECC", "EDOT", "OM", "OMDOT", "GAMMA"),
}
BINARY_SPECIFIC_KEYS = frozenset(k for keys in BINARY_MODEL_KEYS.values() for k in keys)
# why a key is not one of a model's, where more can be said than "not used"
_NOT_USED_HINT = {
    ("ELL1", "H3"): "the orthometric Shapiro delay is binary model ELL1H: give BINARY ELL1H",
    ("ELL1", "H4"): "the orthometric Shapiro delay is binary model ELL1H: give BINARY ELL1H",
    ("ELL1", "STIGMA"): "the orthometric Shapiro delay is binary model ELL1H: give BINARY ELL1H",
    ("ELL1", "NHARMS"): "the orthometric Shapiro delay is binary model ELL1H: give BINARY ELL1H",
    ("ELL1", "ECC"): "ELL1's eccentricity is EPS1/EPS2 (PINT replaces a given ECC by the value "
                     "derived from them)",
    ("ELL1", "OM"): "ELL1's periastron is in EPS1/EPS2 (PINT replaces a given OM by the value "
                    "derived from them)",
    ("ELL1", "T0"): "ELL1's epoch is TASC",
}
# the whole reason where the model's own check said it first (binary_models.py: BT's Shapiro)
_NOT_USED_REASON = {("BT", k): "binary model BT has no Shapiro delay; use DD for M2/SINI"
                    for k in ("M2", "SINI")}
BINARY_KEYS = ("PB", "A1", "TASC", "T0", "FB0", "H3", "EPS1", "EPS2", "ECC", "OM", "KIN", "KOM",
               "K96", "ORBWAVE_OM", "ORBWAVE_EPOCH", "ORBWAVEC0", "ORBWAVES0")
KNOWN_UNITS = ("TDB", "TCB")
KINDS = ("ms", "fd")
# Obliquity of the ecliptic (arcsec) by the ECL names TEMPO/TEMPO2/PINT use (IERS conventions).
BARYCENTRE_SITES = ("@", "SSB", "BARY", "BAT", "BARYCENTER", "BARYCENTRE")

_NUMBER_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")
_SEXAGESIMAL_RE = re.compile(r"^([+-]?)(\d{1,3})(?::(\d{1,2})(?::(\d{1,2}(?:\.\d*)?))?)?$")
_FIT_FLAGS = ("0", "1")


def is_numeric_key(key: str) -> bool:
    return key in NUMERIC_KEYS or bool(_NUMERIC_PATTERN.match(key))


def is_epoch_key(key: str) -> bool:
    return key in EPOCH_KEYS or key.startswith("GLEP_")


@dataclass(frozen=True)
class ParEntry:
    """One parameter: value string, optional fit flag and uncertainty, trailing comment."""

    key: str
    value: str
    fit: str | None = None
    uncertainty: str | None = None
    comment: str = ""
    line: int | None = None


def _normalise_number(text: str) -> str:
    return text.replace("D", "E").replace("d", "e")


def _is_number(text: str) -> bool:
    return bool(_NUMBER_RE.match(text))


def parse_sexagesimal(text: str) -> tuple[int, int, int, float]:
    """Split 'hh:mm:ss.s' / '+dd:mm:ss.s' into (sign, whole, minutes, seconds); ValueError if bad."""
    m = _SEXAGESIMAL_RE.match(text.strip())
    if not m:
        raise ValueError(f"{text!r} is not of the form [+-]dd:mm:ss.sss")
    sign = -1 if m.group(1) == "-" else 1
    whole = int(m.group(2))
    minutes = int(m.group(3) or 0)
    seconds = float(m.group(4) or 0.0)
    if minutes >= 60 or seconds >= 60.0:
        raise ValueError(f"{text!r}: minutes and seconds must be below 60")
    return sign, whole, minutes, seconds


def sexagesimal_to_deg(text: str, hours: bool) -> float:
    sign, whole, minutes, seconds = parse_sexagesimal(text)
    value = whole + minutes / 60.0 + seconds / 3600.0
    return sign * value * (15.0 if hours else 1.0)


def deg_to_sexagesimal(deg: float, hours: bool, decimals: int = 9) -> str:
    """Degrees to 'hh:mm:ss.sss' (hours=True) or '+dd:mm:ss.sss'."""
    value = deg / 15.0 if hours else deg
    sign = "-" if value < 0 else ("" if hours else "+")
    value = abs(value)
    whole = int(value)
    rem = (value - whole) * 60.0
    minutes = int(rem)
    seconds = round((rem - minutes) * 60.0, decimals)
    if seconds >= 60.0:
        seconds -= 60.0
        minutes += 1
    if minutes >= 60:
        minutes -= 60
        whole += 1
    width = 3 + decimals if decimals else 2
    return f"{sign}{whole:02d}:{minutes:02d}:{seconds:0{width}.{decimals}f}"


def mjd_decimal_to_mission(mjd: Decimal) -> MissionTime:
    """An MJD (TDB) held as a Decimal to a MissionTime, exactly to far below 1 ns."""
    with localcontext() as ctx:
        ctx.prec = 50
        seconds = (mjd - Decimal(str(MJD_J2000))) * 86400
        whole = int(seconds.to_integral_value(rounding="ROUND_FLOOR"))
        frac = float(seconds - whole)
    return MissionTime(np.int64(whole), frac)


def mission_to_mjd_decimal(t: MissionTime) -> Decimal:
    """A scalar MissionTime to an MJD (TDB) Decimal (exact: 30+ significant digits)."""
    with localcontext() as ctx:
        ctx.prec = 50
        seconds = Decimal(int(t.sec)) + Decimal(float(t.frac))
        return Decimal(str(MJD_J2000)) + seconds / 86400


def format_value(value) -> str:
    """The string a value is stored as: floats by repr (round-trips), Decimals and ints exactly."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        raise TypeError("a .par value cannot be a bool")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, Decimal):
        return str(value)
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(float(value)):
            raise ValueError(f"a .par value must be finite, got {value!r}")
        return repr(float(value))
    raise TypeError(f"cannot store {type(value).__name__} in a .par file")


@dataclass
class ParFile:
    """An ordered set of .par entries, plus where they came from (for error messages)."""

    entries: dict = field(default_factory=dict)
    source: str = "<memory>"
    header: tuple = ()
    # Lines of fields this project does not use whose layout is not KEY VALUE [FIT] [UNC]
    # (JUMP -fe X v 1 e, T2EFAC -f X v, ...); kept verbatim so foreign files load and round-trip.
    extra_lines: tuple = ()

    # -- reading ------------------------------------------------------------------------------
    @classmethod
    def read(cls, path) -> "ParFile":
        path = Path(path)
        text = read_utf8_text(path, lambda why: ParFileError(str(path), None, None, why))
        return cls.parse(text, source=str(path))

    @classmethod
    def parse(cls, text: str, source: str = "<text>") -> "ParFile":
        entries: dict = {}
        header = []
        extra = []
        # a UTF-8 byte-order mark (some editors write one) is not part of the first key
        text = text[1:] if text.startswith("\ufeff") else text
        for lineno, raw in enumerate(text.splitlines(), start=1):
            stripped = raw.strip()
            if not stripped:
                continue
            # TEMPO's comment: a lone C, or C then any blank ("C CLK ...", "C<TAB>CLK ...")
            if stripped.startswith("#") or stripped == "C" or (stripped[0] == "C"
                                                                and stripped[1].isspace()):
                if not entries:
                    header.append(stripped.lstrip("#").strip() if stripped.startswith("#")
                                  else stripped[1:].strip())
                continue
            body, _, comment = raw.partition("#")
            tokens = body.split()
            key = canonical(tokens[0])
            kind, why = classify_line(key, tokens)
            if kind == "irrelevant" and key in ZERO_IS_ABSENT:
                extra.append(" ".join(tokens))     # a zero A1DOT2 (PINT writes it): no term
                continue
            if kind == "refused":
                raise ParFileError(source, lineno, key, f"not supported: {why}")
            if kind == "irrelevant" and (len(tokens) != 2 or key in entries or key in
                                         {ln.split()[0].upper() for ln in extra}):
                # Per-backend lines (JUMP -fe X v 1 e, T2EFAC -f X v, ...): kept verbatim.
                extra.append(" ".join(tokens) + (f"  # {comment.strip()}" if comment.strip()
                                                  else ""))
                continue
            entry = cls._entry_from_tokens(tokens, key, comment.strip(), lineno, source)
            if key in entries:
                raise ParFileError(source, lineno, key,
                                   f"given twice (first on line {entries[key].line})")
            cls._check_entry(entry, source)
            entries[key] = entry
        par = cls(entries, source, tuple(header), tuple(extra))
        if par.get_str("UNITS", "TDB").upper() == "TCB":
            par = tcb_to_tdb(par)         # as PINT's get_model(allow_tcb=True) converts it
        par.validate()
        return par

    @staticmethod
    def _entry_from_tokens(tokens, key, comment, lineno, source) -> ParEntry:
        """KEY VALUE [FIT] [UNCERTAINTY]; WAVEn takes two values (sine, cosine amplitude)."""
        n_values = 2 if _WAVE_PATTERN.match(key) else 1
        if len(tokens) < 1 + n_values:
            raise ParFileError(source, lineno, key, "no value given" if len(tokens) < 2 else
                               "needs two values (sine and cosine amplitudes, s)")
        value = " ".join(tokens[1:1 + n_values])
        rest = tokens[1 + n_values:]
        fit = unc = None
        if rest and rest[0] in _FIT_FLAGS and len(rest) <= 2:
            fit, rest = rest[0], rest[1:]
        if rest:
            unc = rest[0]
            if len(rest) > 1:
                raise ParFileError(source, lineno, key,
                                   f"unexpected extra tokens {' '.join(rest[1:])!r}")
            if not _is_number(unc):
                raise ParFileError(source, lineno, key, f"uncertainty {unc!r} is not a number")
        return ParEntry(key, value, fit, unc, comment, lineno)

    @staticmethod
    def _check_entry(e: ParEntry, source: str) -> None:
        def bad(reason):
            raise ParFileError(source, e.line, e.key, reason)
        if is_numeric_key(e.key) and not _is_number(e.value):
            bad(f"bad number {e.value!r}")
        if is_numeric_key(e.key) and not math.isfinite(float(_normalise_number(e.value))):
            bad(f"{e.value!r} is not a finite number")
        if is_epoch_key(e.key):
            if not _is_number(e.value):
                bad(f"bad epoch {e.value!r} (an MJD)")
            low, high, why = limit("MJD")
            if not low <= float(_normalise_number(e.value)) <= high:
                bad(f"epoch MJD {e.value} outside {low:g} .. {high:g} ({why}; --par-limit "
                    "MJD=LOW:HIGH if real)")
        if _WAVE_PATTERN.match(e.key) and not all(_is_number(v) for v in e.value.split()):
            bad(f"bad numbers {e.value!r}")
        if e.key == "TZRFRQ" and not (_is_number(e.value) or e.value.lower() == "inf"):
            bad(f"bad frequency {e.value!r} (MHz, or inf)")
        if e.key in ("RAJ", "DECJ"):
            try:
                deg = sexagesimal_to_deg(e.value, hours=(e.key == "RAJ"))
            except ValueError as exc:
                raise ParFileError(source, e.line, e.key, f"bad angle: {exc}") from None
            if e.key == "RAJ" and not 0.0 <= deg < 360.0:
                bad(f"right ascension {e.value} out of range")
            if e.key == "DECJ" and not -90.0 <= deg <= 90.0:
                bad(f"declination {e.value} out of range")
        if e.key == "ELAT" and not -90.0 <= float(_normalise_number(e.value)) <= 90.0:
            bad(f"ecliptic latitude {e.value} out of range")
        if e.key == "UNITS" and e.value.upper() not in KNOWN_UNITS:
            bad(f"time units {e.value!r} not supported (TDB, or TCB: converted to TDB on "
                "reading, as PINT converts it)")
        if e.key == "ECL" and e.value.upper() not in OBLIQUITY_ARCSEC:
            bad(f"unknown ecliptic obliquity {e.value!r} (known: {', '.join(OBLIQUITY_ARCSEC)})")
        if e.key == "TYPE" and e.value not in KINDS:
            bad(f"type {e.value!r} must be 'ms' or 'fd'")

    def _require(self, key: str, reason: str, line=None) -> None:
        if key not in self.entries:
            raise ParFileError(self.source, line, key, reason)

    def _check_position(self) -> None:
        equatorial = [k for k in ("RAJ", "DECJ", "PMRA", "PMDEC") if k in self.entries]
        ecliptic = [k for k in ("ELONG", "ELAT", "PMELONG", "PMELAT", "ECL") if k in self.entries]
        if equatorial and ecliptic:
            raise ParFileError(self.source, self.entries[ecliptic[0]].line, ecliptic[0],
                               f"ecliptic and equatorial astrometry mixed "
                               f"({', '.join(equatorial + ecliptic)})")
        if ecliptic:
            for key in ("ELONG", "ELAT"):
                self._require(key, "missing: an ecliptic position needs ELONG and ELAT "
                                   "(or LAMBDA and BETA)")
        else:
            for key in ("RAJ", "DECJ"):
                self._require(key, "missing required field (position: RAJ/DECJ, or ELONG/ELAT "
                                   "or LAMBDA/BETA)")

    def _check_binary(self) -> None:
        e = self.entries["BINARY"]
        model = e.value.upper()
        if model in BINARY_REFUSED:
            raise ParFileError(self.source, e.line, "BINARY",
                               f"binary model {model} not supported: {BINARY_REFUSED[model]}")
        if model not in BINARY_REQUIRED:
            raise ParFileError(self.source, e.line, "BINARY",
                               f"unknown binary model {e.value!r} "
                               f"(supported: {', '.join(BINARY_REQUIRED)})")
        if "PB" in self.entries and "FB0" in self.entries:
            raise ParFileError(self.source, self.entries["FB0"].line, "FB0",
                               "orbit given both as PB and as FB0; give one")
        if "FB0" not in self.entries:
            self._require("PB", f"missing, required by binary model {model} (PB or FB0)", e.line)
        for key in BINARY_REQUIRED[model]:
            self._require(key, f"missing, required by binary model {model}", e.line)
        if model == "ELL1H":
            for key in ("M2", "SINI") + (("H4",) if "STIGMA" in self.entries else ()):
                if key in self.entries:
                    raise ParFileError(self.source, self.entries[key].line, key,
                                       "not allowed with ELL1H (Shapiro delay from H3 with "
                                       "H4 or STIGMA)")
        used = BINARY_MODEL_KEYS[model]
        for key, entry in self.entries.items():
            if key in BINARY_SPECIFIC_KEYS and key not in used and not (
                    model == "DDK" and key == "SINI"):        # binary_ddk.py says why
                family = "ELL1" if model == "ELL1H" else model
                hint = _NOT_USED_HINT.get((family, key), f"binary model {model} uses "
                                                         f"{', '.join(used)}")
                raise ParFileError(self.source, entry.line, key, _NOT_USED_REASON.get(
                    (family, key), f"not used by binary model {model} ({hint})"))
        if "PB" in self.entries and self.get_float("PB") <= 0.0:
            raise ParFileError(self.source, self.entries["PB"].line, "PB", "must be positive")
        if "FB0" in self.entries and self.get_float("FB0") <= 0.0:
            raise ParFileError(self.source, self.entries["FB0"].line, "FB0", "must be positive")
        ecc = self.get_float("ECC", 0.0)
        if not 0.0 <= ecc < 1.0:
            raise ParFileError(self.source, self.entries["ECC"].line, "ECC",
                               f"eccentricity {ecc} outside [0, 1)")
        sini = self.get_float("SINI", 0.0)
        if not 0.0 <= sini <= 1.0:
            raise ParFileError(self.source, self.entries["SINI"].line, "SINI",
                               f"{sini} outside [0, 1]")

    def validate(self) -> None:
        """Check required fields and the binary model; raise ParFileError if something is wrong."""
        if "PSR" not in self.entries:
            raise ParFileError(self.source, None, "PSR", "missing required field (PSR or PSRJ)")
        self._check_position()
        for key in REQUIRED_KEYS:
            self._require(key, "missing required field")
        if "UNITS" not in self.entries and self.get_float("EPHVER", 0.0) >= 5:
            raise ParFileError(self.source, self.entries["EPHVER"].line, "UNITS",
                               "missing: EPHVER 5 without UNITS is a TEMPO2 TCB file (only TDB "
                               "is supported; give UNITS TDB if the file is TDB)")
        if "BINARY" in self.entries:
            self._check_binary()
        else:
            for key in BINARY_KEYS:
                if key in self.entries:
                    raise ParFileError(self.source, self.entries[key].line, key,
                                       "binary parameter given but no BINARY model")
        self._check_spin()
        self._check_plausible()
        for key in self.entries:
            if key.startswith("GL") and "_" in key and key.split("_")[0] != "GLEP":
                self._require("GLEP_" + key.split("_", 1)[1], f"missing: {key} needs its epoch",
                              self.entries[key].line)
        if "WAVE1" in self.entries or "WAVE_OM" in self.entries:
            self._require("WAVE_OM", "missing: WAVE terms need WAVE_OM")
            self._require("WAVE1", "missing: WAVE_OM given but no WAVE1")

    def _check_plausible(self) -> None:
        """Every numeric field within the bounds of `par_keys.PLAUSIBLE` / `GLITCH_LIMITS`
        (physics or the known population), and ELL1's eccentricity sqrt(EPS1^2 + EPS2^2) < 1."""
        f0 = self.get_float("F0")
        for key, e in self.entries.items():
            if not is_numeric_key(key):
                continue
            why = plausibility_violation(key, self.get_float(key), f0)
            if why:
                raise ParFileError(self.source, e.line, key, why)
        low, high, why = limit("WAVE")
        for key, e in self.entries.items():
            if _WAVE_PATTERN.match(key):
                for amp in (float(_normalise_number(v)) for v in e.value.split()):
                    if not low <= amp <= high:
                        raise ParFileError(self.source, e.line, key,
                                           f"amplitude {amp!r} s outside [{low:g}, {high:g}] s "
                                           f"({why}; --par-limit WAVE=LOW:HIGH if real)")
        if "EPS1" in self.entries and "EPS2" in self.entries:
            ecc = math.hypot(self.get_float("EPS1"), self.get_float("EPS2"))
            if not ecc < 1.0:
                raise ParFileError(self.source, self.entries["EPS1"].line, "EPS1",
                                   f"eccentricity sqrt(EPS1^2 + EPS2^2) = {ecc:g} not below 1 "
                                   "(a bound orbit)")

    def _check_spin(self) -> None:
        """Spin values a rotation-powered pulsar can have (a corrupted file, not a new pulsar)."""
        f0 = self.get_float("F0")
        low, high, why = limit("F0")
        if not (0.0 < f0 <= high and f0 >= low):
            raise ParFileError(self.source, self.entries["F0"].line, "F0",
                               f"{f0!r} Hz outside ({max(low, 0.0):g}, {high:g}] Hz ({why}; "
                               "--par-limit F0=LOW:HIGH if real)")
        f1 = self.get_float("F1", 0.0)
        low, high, why = limit("F1")
        if not low <= f1 <= high:
            bound = high if f1 > high else -low
            raise ParFileError(self.source, self.entries["F1"].line, "F1",
                               f"|F1| = {abs(f1):g} Hz/s above {bound:g} Hz/s ({why}; "
                               "--par-limit F1=LOW:HIGH if real)")

    # -- access -------------------------------------------------------------------------------
    def __contains__(self, key: str) -> bool:
        return key.upper() in self.entries

    def __getitem__(self, key: str) -> str:
        return self.entry(key).value

    def keys(self):
        return self.entries.keys()

    def entry(self, key: str) -> ParEntry:
        try:
            return self.entries[key.upper()]
        except KeyError:
            raise ParFileError(self.source, None, key.upper(), "missing") from None

    @property
    def name(self) -> str:
        return self["PSR"]

    @property
    def binary_model(self) -> str | None:
        return self["BINARY"].upper() if "BINARY" in self else None

    def get_str(self, key: str, default: str | None = None) -> str | None:
        return self[key] if key in self else default

    def get_decimal(self, key: str, default=None) -> Decimal | None:
        if key not in self:
            return None if default is None else Decimal(default)
        e = self.entry(key)
        try:
            return Decimal(_normalise_number(e.value))
        except InvalidOperation:
            raise ParFileError(self.source, e.line, e.key, f"bad number {e.value!r}") from None

    def get_float(self, key: str, default: float | None = None) -> float | None:
        if key not in self:
            return default
        e = self.entry(key)
        try:
            return float(_normalise_number(e.value))
        except ValueError:
            raise ParFileError(self.source, e.line, e.key, f"bad number {e.value!r}") from None

    def get_float_any_line(self, key: str, default: float | None = None) -> float | None:
        """`get_float`, also for a key the flight does not model whose line was kept verbatim
        (`DM 4.33 1 0.001`: fit flag and error make it a verbatim line); the ground's TZR
        conversion needs DM although the X-ray timing model does not."""
        if key in self:
            return self.get_float(key, default)
        for ln in self.extra_lines:
            tokens = ln.split("#", 1)[0].split()
            if len(tokens) >= 2 and canonical(tokens[0]) == key:
                if not _is_number(tokens[1]):
                    raise ParFileError(self.source, None, key, f"bad number {tokens[1]!r}")
                return float(_normalise_number(tokens[1]))
        return default

    def get_mjd(self, key: str) -> MissionTime:
        """An epoch field (MJD TDB) as an exact MissionTime."""
        return mjd_decimal_to_mission(self.get_decimal(key))

    @property
    def ra_rad(self) -> float:
        """ICRS right ascension at POSEPOCH (from RAJ, or converted from ELONG/ELAT)."""
        if "RAJ" in self:
            return math.radians(sexagesimal_to_deg(self["RAJ"], hours=True))
        return equatorial_astrometry(self).ra_rad

    @property
    def dec_rad(self) -> float:
        if "DECJ" in self:
            return math.radians(sexagesimal_to_deg(self["DECJ"], hours=False))
        return equatorial_astrometry(self).dec_rad

    # -- editing ------------------------------------------------------------------------------
    def copy(self) -> "ParFile":
        return ParFile(dict(self.entries), self.source, self.header, self.extra_lines)

    def set(self, key: str, value, comment: str | None = None, uncertainty=None,
            fit: str | None = None) -> "ParFile":
        """Set (or add) a field in place; returns self. Keeps the old comment unless given."""
        key = canonical(key)
        kind, why = classify(key)
        if kind == "refused":
            raise ParFileError(self.source, None, key, f"not supported: {why}")
        old = self.entries.get(key)
        entry = ParEntry(
            key, format_value(value),
            fit if fit is not None else (old.fit if old else None),
            format_value(uncertainty) if uncertainty is not None else (old.uncertainty if old else None),
            comment if comment is not None else (old.comment if old else ""),
            old.line if old else None)
        self._check_entry(entry, self.source)
        self.entries[key] = entry
        return self

    def remove(self, key: str) -> "ParFile":
        self.entries.pop(key.upper(), None)
        return self

    def with_values(self, **values) -> "ParFile":
        """A validated copy with the given fields replaced (comments kept)."""
        par = self.copy()
        for key, value in values.items():
            par.set(key, value)
        par.validate()
        return par

    # -- writing ------------------------------------------------------------------------------
    def to_text(self, comments: bool = True, pint_readable: bool = False) -> str:
        """The file's text. `pint_readable`: no comment after a value (PINT refuses a line
        `KEY VALUE # comment`): each field's comment goes on a comment line of its own above
        it (this reader then drops it: comment lines after the first field are not kept)."""
        lines = [f"# {h}" if h else "#" for h in self.header] if comments else []
        for e in self.entries.values():
            text = f"{e.key:<12} {e.value:>26}"
            if e.fit is not None:
                text += f" {e.fit}"
            if e.uncertainty is not None:
                text += f" {e.uncertainty:>12}" if e.fit is not None else f"   {e.uncertainty:>12}"
            if comments and e.comment and pint_readable:
                lines.append(f"# {e.key}: {e.comment}")
            elif comments and e.comment:
                text += f"  # {e.comment}"
            lines.append(text)
        for line in self.extra_lines:
            body, _, comment = line.partition("#")
            if comments and comment.strip() and pint_readable:
                lines.append(f"# {body.split()[0]}: {comment.strip()}")
            lines.append(line if comments and not pint_readable else body.rstrip())
        return "\n".join(lines) + "\n"

    def write(self, path, pint_readable: bool = False) -> None:
        Path(path).write_text(self.to_text(pint_readable=pint_readable), encoding="utf-8")

    def same_values(self, other: "ParFile") -> bool:
        """True when both hold the same keys with the same values, flags and uncertainties."""
        def strip(p):
            return ({k: replace(e, line=None, comment="") for k, e in p.entries.items()},
                    tuple(ln.split("#", 1)[0].rstrip() for ln in p.extra_lines))
        return strip(self) == strip(other)
