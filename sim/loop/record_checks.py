"""Checks of a replay load document (a recording's CONFIG, EVENTS and UPLINKS) before it runs.

A recording's checksums say it was not corrupted after it was written; these checks say that what
was written is something the flight software can be given: a cycle count that matches the run's
length and its events, uplinked timing models with physical spin parameters (read by the par
reader before the timing model is built), pulsars the document names, validity windows that run
forwards. Each failure names the file, the table, the row or key, the value and the limit.
"""

from __future__ import annotations

import math

from ephemeris.constants import DAY_S
from ephemeris.errors import InputError
from ephemeris.par_keys import MAX_ABS_F1_HZ_S, MAX_F0_HZ
from ephemeris.parfile import ParFile
from sim.scenario.limits import MAX_CYCLES
# F0 and |F1|: the par reader's own limits (`ephemeris.par_keys`: the population's, accreting
# pulsars included), so that a recording holds what `xnav toa` and the flight load accept
MAX_ABS_F2_HZ_S2 = 1e-18
PEPOCH_MJD = (40_000.0, 70_000.0)   # 1968 .. 2050


class RecordingError(InputError):
    """A recording that cannot be replayed: says which file and what is wrong."""


def checked_model_from_text(model_from_text, where: str):
    """`model_from_text` behind a par-file sanity check (F0, F1, F2, PEPOCH finite and in range)."""
    def build(text: str):
        try:
            par = ParFile.parse(text, source=where)
            f0, f1 = par.get_float("F0"), par.get_float("F1", 0.0)
            f2 = par.get_float("F2", 0.0)
            pepoch = float(par.get_decimal("PEPOCH"))
        except RecordingError:
            raise
        except Exception as exc:  # the par reader's ParFileError, or a number it cannot convert
            raise RecordingError(f"{where}: uplinked par file: {type(exc).__name__}: {exc}") \
                from None
        for key, v, ok, limit in (
                ("F0", f0, 0 < f0 <= MAX_F0_HZ, f"0 < F0 <= {MAX_F0_HZ} Hz"),
                ("F1", f1, abs(f1) <= MAX_ABS_F1_HZ_S, f"|F1| <= {MAX_ABS_F1_HZ_S} Hz/s"),
                ("F2", f2, abs(f2) <= MAX_ABS_F2_HZ_S2, f"|F2| <= {MAX_ABS_F2_HZ_S2} Hz/s^2"),
                ("PEPOCH", pepoch, PEPOCH_MJD[0] <= pepoch <= PEPOCH_MJD[1],
                 f"MJD {PEPOCH_MJD[0]:g} .. {PEPOCH_MJD[1]:g}")):
            if not (math.isfinite(v) and ok):
                raise RecordingError(f"{where}: uplinked par file: {key} = {v!r} out of range "
                                     f"({limit})")
        return model_from_text(text)
    return build


def check_recording(rec, path: str) -> None:
    """Refuse a recording whose load document cannot be a run the navigator was given."""
    def fail(msg):
        raise RecordingError(f"{path}: {msg}")

    meta, cfg = rec.meta, rec.config
    n = meta.get("n_cycles")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_CYCLES:
        fail(f"PRIMARY/CONFIG: n_cycles = {n!r} must be an integer in 1 .. {MAX_CYCLES}")
    try:
        cycle_s = float(cfg["config"]["cycle_s"])
        days = float(meta["days"])
        pulsars = list(cfg["pulsars"])
    except (KeyError, TypeError, ValueError) as exc:
        fail(f"CONFIG: missing or bad key {exc}")
    if not (math.isfinite(cycle_s) and cycle_s > 0 and math.isfinite(days) and days > 0):
        fail(f"CONFIG: cycle_s = {cycle_s!r} and days = {days!r} must be finite and > 0")
    expected = days * DAY_S / cycle_s
    if abs(n - expected) > 1.0:
        fail(f"CONFIG: n_cycles = {n} does not match days = {days} at cycle_s = {cycle_s} s "
             f"({expected:.0f} cycles)")
    if len(rec.event_cycles) and (rec.event_cycles.min() < 0 or rec.event_cycles.max() >= n):
        i = int(((rec.event_cycles < 0) | (rec.event_cycles >= n)).argmax())   # the first bad row
        fail(f"EVENTS row {i}: CYCLE {int(rec.event_cycles[i])} outside 0 .. {n - 1} (the "
             f"cycles of this recording's run, n_cycles = {n})")
    for i, (cycle, item) in enumerate(rec.uplinks):
        where = f"UPLINKS row {i}"
        if not 0 <= cycle < n:
            fail(f"{where}: CYCLE {cycle} outside 0 .. {n - 1}")
        pulsar = getattr(item, "pulsar", "")
        if pulsar and pulsar not in pulsars:
            fail(f"{where}: pulsar {pulsar!r} is not in the document's pulsars "
                 f"({', '.join(pulsars)})")
        if hasattr(item, "valid_until") and not item.valid_from < item.valid_until:
            fail(f"{where}: validity window inverted or empty (valid_from {item.valid_from} "
                 f">= valid_until {item.valid_until})")
