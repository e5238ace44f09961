"""Tempo2 .tim files, FORMAT 1: writer, and a small reader for the round trip.

A TOA line is ``name freq_MHz MJD error_us site [-flag value ...]``. The MJD is written from the
exact two-part time with 16 decimals (1e-16 d = 9 ps). Our TOAs are SSB TDB epochs whatever the
event file's TIMEREF (`sim.ground.toa_pipeline` barycentres every photon, within 10 ns of PINT),
so the site is ``@`` (barycentre: PINT and Tempo2 then apply no clock, observatory or solar-
system delay) and the frequency 0 (Tempo/Tempo2/PINT: infinite, no dispersion delay). Writing
the observatory instead would hand PINT spacecraft-local TOAs it can only place with the orbit
file, which a .tim cannot name.
The reader understands FORMAT 1 TOA lines, comments (``#``, ``C ``) and the FORMAT/MODE
commands; any other command (INCLUDE, JUMP, TIME, EFAC, ...) is refused by name and line, and
so is a TOA whose MJD is not finite, whose error is not finite and positive or whose frequency
is negative or not finite.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

from ephemeris.par_keys import MJD_RANGE
from ephemeris.parfile import mission_to_mjd_decimal
from ephemeris.text_files import read_utf8_text
from sim.formats import FormatError

MJD_DECIMALS = Decimal("1e-16")
# a .tim of a million TOAs (~100 bytes a line) is ~100 MB; the reader holds the text in memory
MAX_TIM_BYTES = 256 * 1024**2
# TOA epochs read: MJD 15020 (1900) .. 85000 (2091), the par reader's epoch range
# (ephemeris.par_keys.MJD_RANGE); PINT parses any integer.fraction MJD (-5 too) but no clock
# or ephemeris covers such a TOA, and 1e300 or 1e5 it refuses (int() of the integer part)
_MJD_TEXT_RE = re.compile(r"^\d+(\.\d*)?$")
ACCEPTED_COMMANDS = ("FORMAT", "MODE")


@dataclass
class TimToa:
    name: str
    freq_mhz: float
    mjd: Decimal
    error_us: float
    site: str
    flags: dict = field(default_factory=dict)


def toa_line(name: str, toa, error_us: float, site: str = "@", freq_mhz: float = 0.0,
             flags: dict | None = None) -> str:
    """One FORMAT 1 line for a MissionTime `toa` (TDB)."""
    mjd = mission_to_mjd_decimal(toa).quantize(MJD_DECIMALS)
    text = f"{name} {freq_mhz:.6f} {mjd} {error_us:.6f} {site}"
    for key, value in (flags or {}).items():
        text += f" -{key} {value}"
    return text


def _flag_value(text: str) -> str:
    """A flag value is one token: blanks would split it (PINT and Tempo2 read by whitespace)."""
    return "_".join(str(text).split()) or "unknown"


def write_tim(path, toas: list[dict], name_prefix: str = "xnav", telescope: str = "",
              instrument: str = "") -> int:
    """Write the usable records of `toa_pipeline.estimate_toas` (status ok); returns the count.

    Flags (PINT and Tempo2 keep any -flag value; these are the names they use): -i the
    instrument and -f telescope_instrument (Tempo2's backend and frontend/backend flags, used to
    group TOAs and to JUMP them), -pn the pulse number (the integer model phase of the TOA,
    which PINT uses with track_mode="use_pulse_numbers"), -nph photons, -h H-test, -chi2 the
    template-mismatch chi-square, -span the span index. Empty telescope/instrument: no -i/-f."""
    lines = ["FORMAT 1"]
    n = 0
    for i, rec in enumerate(toas):
        if rec.get("status") != "ok":
            continue
        flags = {}
        if instrument:
            flags["i"] = _flag_value(instrument)
        if telescope or instrument:
            flags["f"] = _flag_value("_".join(x for x in (telescope, instrument) if x))
        if rec.get("pulse_number") is not None:
            flags["pn"] = str(int(rec["pulse_number"]))
        flags.update({"h": f"{rec['h_test']:.2f}", "chi2": f"{rec['mismatch']['chi2']:.2f}",
                      "nph": str(rec["n_events"]), "span": str(i)})
        lines.append(toa_line(f"{name_prefix}_{i}", rec["toa"], rec["sigma_us"], flags=flags))
        n += 1
    Path(path).write_text("\n".join(lines) + "\n")
    return n


def read_tim(path) -> list[TimToa]:
    """Read FORMAT 1 TOA lines; unsupported commands are refused naming the line. A missing,
    non-regular (FIFO, device, directory), oversized or non-UTF-8 file is refused by name."""
    path = Path(path)
    text = read_utf8_text(path, lambda why: FormatError(f".tim file {path}: {why}"),
                          MAX_TIM_BYTES)
    out = []
    fmt1 = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("C "):
            continue
        parts = s.split()
        head = parts[0].upper()
        if head in ACCEPTED_COMMANDS:
            fmt1 = fmt1 or (head == "FORMAT" and parts[1:2] == ["1"])
            continue
        if not fmt1:
            raise FormatError(f"{path}, line {lineno}: no 'FORMAT 1' before the first TOA")
        if len(parts) < 5:
            raise FormatError(f"{path}, line {lineno}: not a FORMAT 1 TOA line: {s!r}")
        try:
            freq, mjd, err = float(parts[1]), Decimal(parts[2]), float(parts[3])
        except Exception:
            raise FormatError(f"{path}, line {lineno}: command or malformed TOA "
                              f"{parts[0]!r} not supported") from None
        if not (mjd.is_finite() and math.isfinite(err) and err > 0 and math.isfinite(freq)
                and freq >= 0):
            raise FormatError(f"{path}, line {lineno}: TOA {parts[0]!r} needs a finite MJD, a "
                              f"finite positive error and a frequency >= 0 (MHz; 0 = infinite)"
                              f", got {parts[2]}, {parts[3]}, {parts[1]}")
        if not (_MJD_TEXT_RE.match(parts[2]) and MJD_RANGE[0] <= mjd <= MJD_RANGE[1]):
            raise FormatError(f"{path}, line {lineno}: TOA {parts[0]!r}: MJD {parts[2]} is not "
                              f"an MJD in {MJD_RANGE[0]:.0f} .. {MJD_RANGE[1]:.0f} (1900-2091) "
                              "written as integer.fraction")
        rest = parts[5:]
        if len(rest) % 2:
            raise FormatError(f"{path}, line {lineno}: flags must come in -key value pairs")
        flags = {}
        for k in range(0, len(rest), 2):
            key = rest[k].lstrip("-")
            if key in flags:
                # PINT (pint.toa) and Tempo2 keep one value per flag: the other would be lost
                raise FormatError(f"{path}, line {lineno}: flag -{key} given twice ({flags[key]} "
                                  f"and {rest[k + 1]}): a flag has one value")
            flags[key] = rest[k + 1]
        out.append(TimToa(parts[0], freq, mjd, err, parts[4], flags))
    return out
