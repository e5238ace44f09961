"""`xnav phases` (events + par -> a copy of the event file with PULSE_PHASE, ABS_PHASE), in
process (`inproc`), on mutated copies of the real NICER file of J0218+4232 (barycentred, TDB;
its first 300 events, every column, and its GTIs) and of its par file.

Inputs: the event file mutated (`fitsmut.mutate_table_file`: header time keywords, a TIME or PI
value, rows, units, bytes) 55 %; its existing PULSE_PHASE column retyped or removed, or an
ABS_PHASE column added in another type, 15 %; the par mutated (`textmut.mutate_lines`) 20 %;
hostile paths (--out on the input, a directory, a missing input, --orbit on barycentred times)
10 %. --absphase on half of them.

Oracle of an accepted call (exit 0):
- the input files unchanged (SHA-256), the JSON summary parses;
- the written file, by astropy: the input's HDUs in order, every HDU but the events table with
  the same data, the events table with the same rows and every input column's bytes except
  PULSE_PHASE/ABS_PHASE; PULSE_PHASE in [0, 1) on the rows phased, -1 elsewhere, and the
  summary's n_rows / n_phased those counts;
- each phased row's phase is PINT's (`pint_photons`) for the photon's time as astropy reads the
  mutated header (MJDREF + TIMEZERO + TIME in TIMESYS; at the barycentre in TDB for TIMEREF
  SOLARSYSTEM, at the geocentre for GEOCENTRIC) and the par as PINT reads it: PULSE_PHASE within
  1e-5 cycles of PINT's fraction, ABS_PHASE PINT's integer. A par PINT refuses, a TIMEREF PINT
  cannot place, or PINT runs past `pint_max` calls: counted (extra counters), judged by the
  rest only.
A refusal: exit 2, one `error:` line naming the file or flag that was changed.
"""

from __future__ import annotations

import functools
import hashlib
import json
import warnings
from pathlib import Path

import numpy as np
from astropy.io import fits

from benchmarks.fuzzing import pint_photons as pp
from benchmarks.fuzzing.fitsmut import astropy_times, hdul_from_bytes, mutate_table_file, to_bytes
from benchmarks.fuzzing.inproc import judge_exit, run_xnav
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines, what_changed

N_ROWS = 300
RETYPES = ["E", "J", "I", "B", "2D", "8A", "K", "L"]


def _sha(path) -> str | None:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None


def retype_phase_column(raw: bytes, rng) -> tuple[bytes, str]:
    """The events table's PULSE_PHASE stored in another FITS type, or removed, or an ABS_PHASE
    column added in another type (what a file phased by another tool may hold)."""
    hdul = hdul_from_bytes(raw)
    ev = hdul["EVENTS"]
    cols = [c for c in ev.columns if c.name != "PULSE_PHASE"]
    op = int(rng.integers(3))
    n = len(ev.data)
    fmt = RETYPES[int(rng.integers(len(RETYPES)))]
    if op == 0:
        what = "PULSE_PHASE removed"
    else:
        name = "PULSE_PHASE" if op == 1 else "ABS_PHASE"
        shape = (n, 2) if fmt == "2D" else (n,)
        values = np.zeros(shape) + 0.25 if fmt not in ("8A", "L") else (
            np.array(["x"] * n) if fmt == "8A" else np.zeros(n, bool))
        cols.append(fits.Column(name=name, format=fmt, array=values))
        if op == 2:
            cols.append(ev.columns["PULSE_PHASE"])
        what = f"{name} stored as FITS {fmt}"
    hdul["EVENTS"] = fits.BinTableHDU.from_columns(cols, header=ev.header, name="EVENTS")
    return to_bytes(hdul), what


@functools.lru_cache(maxsize=2)
def _base(base_raw: bytes):
    """PINT's model of the base par, astropy's times of the base file and PINT's phases of them
    (once per base: `xnav template`'s class shares `xnav phases`')."""
    model = pp.pint_model_of(pp.par_text())
    h = hdul_from_bytes(base_raw)
    times = astropy_times(h["EVENTS"], h[0], "TIME")
    return model, times, pp.pint_phases(model, times)


class Reference:
    """PINT's phases of the base file with the base par (computed once), and PINT's model of a
    par text (cached for the base)."""

    def __init__(self, base_raw: bytes, pint_max: int):
        self.base_par = pp.par_text()
        self.model, self.base_times, self.base_phase = _base(base_raw)
        self.calls_left = pint_max

    def phases(self, par_text: str, times, obs: str, tally: Tally):
        """(int, frac) by PINT, or None (counted) when PINT refuses the par or is spent."""
        if par_text == self.base_par and obs == "@" and times.shape == self.base_times.shape \
                and times.scale == "tdb" and np.all((times - self.base_times).sec == 0.0):
            return self.base_phase
        if self.calls_left <= 0:
            tally.extra["phases_not_pint_checked"] += 1
            return None
        self.calls_left -= 1
        try:
            model = self.model if par_text == self.base_par else pp.pint_model_of(par_text)
        except Exception:  # noqa: BLE001 -- PINT refusing a par is PINT's business
            tally.extra["pint_refused_par"] += 1
            return None
        try:
            return pp.pint_phases(model, times, obs=obs)
        except Exception:  # noqa: BLE001
            tally.extra["pint_refused_times"] += 1
            return None


def output_wrong(src_raw: bytes, out: Path, summary: dict, absphase: bool) -> tuple[str, list]:
    """('' or what is wrong, the rows phased) of the written copy against its source."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = hdul_from_bytes(src_raw)
        got = fits.open(out, memmap=False)
    if [h.name for h in got] != [h.name for h in src]:
        return f"HDUs {[h.name for h in got]}, source {[h.name for h in src]}", []
    i_ev = [h.name for h in src].index("EVENTS")
    for i, (a, b) in enumerate(zip(src, got)):
        if i == i_ev or a.data is None:
            continue
        if np.asarray(a.data).tobytes() != np.asarray(b.data).tobytes():
            return f"HDU {a.name} changed", []
    a, b = src[i_ev], got[i_ev]
    if len(a.data) != len(b.data):
        return f"events table {len(b.data)} rows, source {len(a.data)}", []
    for name in a.columns.names:
        if name in ("PULSE_PHASE", "ABS_PHASE"):
            continue
        if name not in b.columns.names:
            return f"column {name} dropped", []
        if np.asarray(a.data[name]).tobytes() != np.asarray(b.data[name]).tobytes():
            return f"column {name} changed", []
    if "PULSE_PHASE" not in b.columns.names or (absphase and "ABS_PHASE" not in b.columns.names):
        return "phase column missing", []
    ph = np.asarray(b.data["PULSE_PHASE"], np.float64)
    if ph.ndim != 1:
        return f"PULSE_PHASE of shape {ph.shape}", []
    phased = np.flatnonzero(ph != -1)
    if not np.all((ph[phased] >= 0) & (ph[phased] < 1)):
        return "PULSE_PHASE outside [0, 1)", []
    if summary.get("n_rows") != len(ph) or summary.get("n_phased") != phased.size:
        return (f"summary n_rows {summary.get('n_rows')} n_phased {summary.get('n_phased')}; "
                f"the file {len(ph)} rows, {phased.size} phased"), []
    return "", [phased, ph, np.asarray(b.data["ABS_PHASE"]) if absphase else None]


def observatory(hdul):
    """PINT's observatory for the events' TIMEREF: '@' (SOLARSYSTEM), 'geocenter' (GEOCENTRIC),
    None for times PINT cannot place without the craft's orbit."""
    ev = hdul["EVENTS"]
    timeref = str(ev.header.get("TIMEREF", hdul[0].header.get("TIMEREF", ""))).strip().upper()
    return {"SOLARSYSTEM": "@", "GEOCENTRIC": "geocenter"}.get(timeref)


def phase_wrong(ref: Reference, src_raw: bytes, par_text: str, phased, ph, abs_int,
                tally: Tally) -> str:
    h = hdul_from_bytes(src_raw)
    ev = h["EVENTS"]
    try:
        times = astropy_times(ev, h[0], "TIME")
    except Exception as exc:  # noqa: BLE001 -- we accepted what astropy cannot place
        return f"accepted; astropy cannot interpret the times: {type(exc).__name__}: {exc}"
    obs = observatory(h)
    if obs is None:
        tally.extra["phases_not_pint_checked"] += 1
        return ""
    if obs == "@" and times.scale != "tdb":
        times = times.tdb
    got = ref.phases(par_text, times[phased] if phased.size != len(times) else times, obs, tally)
    if got is None:
        return ""
    k, f = got
    if phased.size != len(times) and len(k) == len(times):
        k, f = k[phased], f[phased]
    d = pp.wrapped(ph[phased] - f)
    if not np.all(np.abs(d) <= pp.PHASE_TOL_CYCLES):
        i = int(np.argmax(np.abs(d)))
        return f"PULSE_PHASE - PINT up to {d[i]:.3g} cycles (row {phased[i]})"
    if abs_int is not None:
        near_half = np.abs(np.abs(f) - 0.5) < pp.PHASE_TOL_CYCLES
        bad = (np.asarray(abs_int)[phased] != k) & ~near_half
        if np.any(bad):
            i = int(np.argmax(bad))
            return f"ABS_PHASE {abs_int[phased[i]]} where PINT's cycle is {k[i]} (row {phased[i]})"
    tally.extra["phases_pint_checked"] += 1
    return ""


def make_case(rng, base_raw: bytes, work: Path, k: int):
    """(argv, event bytes, par text, files given, names a refusal should name, description)."""
    ev, par, out = work / f"ph{k % 4}.fits", work / f"ph{k % 4}.par", work / f"ph{k % 4}_out.fits"
    raw, par_text, what = base_raw, pp.par_text(), "unchanged"
    argv_extra, names = [], []
    r = rng.random()
    if r < 0.55:
        raw, what = mutate_table_file(base_raw, rng, ("EVENTS",), ("TIME", "PI"))
        names = [ev]
    elif r < 0.70:
        raw, what = retype_phase_column(base_raw, rng)
        names = [ev, out]
    elif r < 0.90:
        par_text = mutate_lines(par_text, rng)
        what, names = "par " + what_changed(pp.par_text(), par_text), [par]
    else:
        op = int(rng.integers(4))
        what = ("--out on --events", "--out a directory", "--events missing",
                "--orbit with barycentred times")[op]
        if op == 0:
            out, names = ev, ["--out", ev]
        elif op == 1:
            out = work / "adir"
            out.mkdir(exist_ok=True)
            names = [out, "--out"]
        elif op == 2:
            names = [work / "missing.fits"]
        else:
            argv_extra, names = ["--orbit", str(pp.REAL / "lat_spacecraft_weekly_w323_p202_v001.fits")], ["--orbit"]
    ev.write_bytes(raw)
    par.write_text(par_text, errors="replace")
    events_arg = work / "missing.fits" if what == "--events missing" else ev
    argv = ["phases", "--events", str(events_arg), "--par", str(par), "--out", str(out),
            "--json"] + argv_extra
    if rng.random() < 0.5:
        argv.append("--absphase")
    return argv, raw, par_text, [ev, par], names, out, what


def fuzz_phases(n: int, rng, workdir: Path, timeout_s: float = 60.0, pint_max: int = 200) -> Tally:
    base_raw = pp.nicer_cut(N_ROWS)
    ref = Reference(base_raw, pint_max)
    tally = Tally()
    work = workdir / "phases"
    work.mkdir(exist_ok=True)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for k in range(n):
            argv, raw, par_text, inputs, names, out, what = make_case(rng, base_raw, work, k)
            if out.is_file():
                out.unlink()
            before = [_sha(p) for p in inputs]
            rc, stdout, stderr, exc = run_xnav(argv, timeout_s)
            verdict = judge_exit(rc, stderr, exc, names, timeout_s)
            if verdict is None:
                verdict = judge_ok(ref, argv, raw, par_text, inputs, before, out, stdout, tally)
            tally.add(verdict[0], what, verdict[1])
    return tally


def judge_ok(ref, argv, raw, par_text, inputs, before, out, stdout, tally):
    if [_sha(p) for p in inputs] != before:
        return "silently_wrong", "exit 0 and an input file was overwritten"
    try:
        summary = json.loads(stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return "silently_wrong", "exit 0 and --json output that is not JSON"
    try:
        why, got = output_wrong(raw, out, summary, "--absphase" in argv)
    except Exception as exc:  # noqa: BLE001 -- astropy cannot read what we wrote, or the input
        return "silently_wrong", f"output or input unreadable by astropy: {type(exc).__name__}: {exc}"
    if why:
        return "silently_wrong", why
    why = phase_wrong(ref, raw, par_text, *got, tally)
    return ("silently_wrong", why) if why else ("ran_ok", "")
