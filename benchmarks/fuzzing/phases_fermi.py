"""`xnav phases --orbit` (spacecraft-local photon times barycentred with the craft's orbit), in
process (`inproc`), on mutated copies of the real Fermi-LAT FT1 file of J0030+0451 (27 events,
every column, the GTIs around them) and its weekly FT2 spacecraft file, with the J0030 par.

Inputs: the FT1 file mutated (`fitsmut.mutate_table_file`: time keywords, a TIME value, rows,
units, bytes) 50 %; the FT2 file mutated the same way (SC_DATA: START, STOP, SC_POSITION) 40 %;
the base files 10 % (the oracle's own check).

Oracle of an accepted call (exit 0): the copy as `phases.output_wrong` checks it (HDUs, rows,
every other column unchanged, PULSE_PHASE in [0, 1), the summary's counts), and its phases
PINT's for the same two mutated files read by PINT itself, as its `photonphase` does
(`get_satellite_observatory("Fermi", FT2)`, `get_Fermi_TOAs(FT1)`, `model.phase(abs_phase=
True)`, DE421, offline): the two sets of photons matched in time order, each phase within 1e-5
cycles. A pair of files PINT refuses, or PINT past `pint_max` calls: counted, judged by the copy
alone. A refusal: exit 2, one `error:` line naming the file changed.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np
from astropy.io import fits

from benchmarks.fuzzing import pint_photons as pp
from benchmarks.fuzzing.fitsmut import mutate_table_file, to_bytes
from benchmarks.fuzzing.inproc import judge_exit, run_xnav
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.phases import output_wrong

FT1 = pp.REAL / "J0030+0451_w323_ft1weights.fits"
FT2 = pp.REAL / "lat_spacecraft_weekly_w323_p202_v001.fits"
PAR = pp.REAL / "J0030+0451_post.par"


def _sha(path) -> str | None:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None


def base_ft1() -> bytes:
    """The FT1 file with the GTIs within a day of its events (39,098 GTIs otherwise)."""
    with fits.open(FT1, memmap=False) as src:
        ev = src["EVENTS"]
        t0, t1 = float(ev.data["TIME"].min()), float(ev.data["TIME"].max())
        gti = src["GTI"]
        keep = (gti.data["STOP"] >= t0 - 86400) & (gti.data["START"] <= t1 + 86400)
        return to_bytes(fits.HDUList([
            fits.PrimaryHDU(header=src[0].header),
            fits.BinTableHDU(ev.data, header=ev.header, name="EVENTS"),
            fits.BinTableHDU(gti.data[keep], header=gti.header, name="GTI")]))


def pint_fermi_phases(ft1: Path, ft2: Path):
    """(TOA MJDs in time order, fraction in that order) by PINT reading both files."""
    from pint.fermi_toas import get_Fermi_TOAs
    from pint.observatory.satellite_obs import get_satellite_observatory

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        get_satellite_observatory("Fermi", str(ft2), overwrite=True, apply_gps2utc=False)
        model = pp.pint_model_of(PAR.read_text())
        toas = get_Fermi_TOAs(str(ft1), fermiobs="Fermi", ephem="DE421",
                              planets=bool(model.PLANET_SHAPIRO.value))
        ph = model.phase(toas, abs_phase=True)
    mjd = np.asarray(toas.get_mjds().value, np.float64)
    order = np.argsort(mjd, kind="stable")
    return mjd[order], np.asarray(ph.frac.value, np.float64)[order]


def fuzz_phases_fermi(n: int, rng, workdir: Path, timeout_s: float = 60.0,
                      pint_max: int = 1000) -> Tally:
    ft1_raw, ft2_raw = base_ft1(), FT2.read_bytes()
    tally = Tally()
    work = workdir / "phases_fermi"
    work.mkdir(exist_ok=True)
    ft1, ft2, out = work / "ft1.fits", work / "ft2.fits", work / "out.fits"
    pint_left = pint_max
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for _ in range(n):
            a, b, what, names = ft1_raw, ft2_raw, "unchanged", []
            r = rng.random()
            if r < 0.5:
                a, what = mutate_table_file(ft1_raw, rng, ("EVENTS",), ("TIME",))
                names = [ft1]
            elif r < 0.9:
                b, what = mutate_table_file(ft2_raw, rng, ("SC_DATA",),
                                            ("START", "STOP", "SC_POSITION"))
                what, names = "FT2 " + what, [ft2]
            ft1.write_bytes(a)
            ft2.write_bytes(b)
            if out.is_file():
                out.unlink()
            before = [_sha(ft1), _sha(ft2)]
            rc, stdout, stderr, exc = run_xnav(
                ["phases", "--events", str(ft1), "--par", str(PAR), "--orbit", str(ft2), "--out",
                 str(out), "--json"], timeout_s)
            verdict = judge_exit(rc, stderr, exc, names, timeout_s)
            if verdict is None:
                verdict = _judge_ok(a, ft1, ft2, out, before, stdout, tally, pint_left > 0)
                pint_left -= 1
            tally.add(verdict[0], what, verdict[1])
    return tally


def _judge_ok(raw, ft1, ft2, out, before, stdout, tally, pint_allowed: bool):
    if [_sha(ft1), _sha(ft2)] != before:
        return "silently_wrong", "exit 0 and an input file was overwritten"
    try:
        summary = json.loads(stdout.strip().splitlines()[-1])
        why, got = output_wrong(raw, out, summary, False)
    except Exception as exc:  # noqa: BLE001
        return "silently_wrong", f"output unreadable: {type(exc).__name__}: {exc}"
    if why:
        return "silently_wrong", why
    if not pint_allowed:
        tally.extra["phases_not_pint_checked"] += 1
        return "ran_ok", ""
    phased, ph, _ = got
    try:
        mjd, frac = pint_fermi_phases(ft1, ft2)
    except Exception:  # noqa: BLE001 -- PINT refusing a file is PINT's business
        tally.extra["pint_refused_files"] += 1
        return "ran_ok", ""
    with fits.open(out, memmap=False) as h:
        t = np.asarray(h["EVENTS"].data["TIME"], np.float64)[phased]
    ours = ph[phased][np.argsort(t, kind="stable")]
    if ours.size != frac.size:
        return "silently_wrong", f"{ours.size} photons phased, PINT reads {frac.size}"
    d = pp.wrapped(ours - frac)
    if np.any(np.abs(d) > pp.PHASE_TOL_CYCLES):
        return "silently_wrong", f"PULSE_PHASE - PINT up to {np.max(np.abs(d)):.3g} cycles"
    tally.extra["phases_pint_checked"] += 1
    return "ran_ok", ""
