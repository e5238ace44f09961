"""`xnav template` (events + par -> a Fourier template file), in process (`inproc`), on mutated
copies of the real NICER file of J0218+4232 (its first 300 events, every column, its GTIs)
with the fixed par, and fuzzed flags (--harmonics, --energy-kev, --pi-range, --min-weight,
--weight-column, --no-gti) and hostile --out paths.

Oracle of an accepted call (exit 0), each part independent of the code under test:
- the inputs unchanged (SHA-256), the JSON summary parses;
- the photons: the rows astropy's reading of the mutated file selects (inside a GTI by astropy's
  START/STOP unless --no-gti, lo <= PI < hi, NICER's 10 eV PI channels for a keV band; rows
  within 1e-6 s of a GTI edge make the input unjudged) are the summary's n_photons;
- their phases are PINT's (`pint_photons`, astropy's times at the barycentre for TIMEREF
  SOLARSYSTEM, the geocentre for GEOCENTRIC, else not judged; the base's computed once) and
  the file's harmonics (read by hand per PINT's LCEmpiricalFourier format: '#' lines skipped,
  'alpha beta' per harmonic) are the Hann-tapered trigonometric moments of those phases with
  the H-test's harmonic count, derived from the papers the code cites: Z^2_m = 2/n sum_{k<=m}
  |sum_j exp(-2 pi i k phi_j)|^2, H = Z^2_m - 4 m + 4 (de Jager et al. 1989; de Jager &
  Buesching 2010), m the argmax up to --harmonics; c_k = sum_j exp(-2 pi i k phi_j) / n times
  (1 + cos(pi k / (m + 1))) / 2, alpha = Re c, beta = -Im c; to 2 pi k 1e-5 (PINT's phases
  against ours, 1e-5 cycles);
- the summary's peak_phase is the argmax of 1 + 2 sum (alpha cos + beta sin) on the 4096-point
  grid of the file's coefficients (one grid step).
PINT past `pint_max` calls (times moved by the mutation): counted, judged by the rest only.
A refusal: exit 2, one `error:` line naming the file or flag changed.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np

from benchmarks.fuzzing import pint_photons as pp
from benchmarks.fuzzing.events import expected_rows
from benchmarks.fuzzing.fitsmut import astropy_times, hdul_from_bytes, mutate_table_file
from benchmarks.fuzzing.inproc import judge_exit, run_xnav
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.phases import Reference, observatory

N_ROWS = 300
NICER_KEV_PER_PI = 0.01      # NICER's PI channel: 10 eV (the mission's calibration)
GRID = 4096
FLAGS = {
    "--harmonics": ["0", "-1", "1", "2", "7", "20", "64", "65", "1000000000"],
    "--energy-kev": ["0.3 12", "1 2", "2 1", "nan 1", "0 0", "-1 1e9", "inf inf", "0.5 0.50001"],
    "--pi-range": ["30 1200", "0 0", "100 50", "-5 10", "200 201", "30 100"],
    "--min-weight": ["0.5", "nan", "-1", "2", "0"],
    "--weight-column": ["PI", "NOPE", "TIME", "PI_RATIO"],
    "--no-gti": [None],
}


def _sha(path) -> str | None:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None


def read_harmonics(path) -> np.ndarray:
    """alpha_k - i beta_k of a LCEmpiricalFourier file, read by its format's rule (PINT's: every
    line holding '#' skipped; the label line; 'alpha beta' per harmonic)."""
    coeffs = []
    lines = [ln.strip() for ln in Path(path).read_text().splitlines() if ln.strip()]
    for i, s in enumerate(lines):
        if "#" in s or (i == 0 and "fourier" in s.split()):
            continue
        a, b = (float(x) for x in s.split())
        coeffs.append(complex(a, -b))
    return np.array(coeffs)


def expected_template(phases, weights, asked: int):
    """(c_k tapered, m, H per m) by the formulas of the module docstring (weights w: Kerr 2011,
    c_k = sum w exp / sum w^2, Z^2 with 2 / sum w^2)."""
    w = np.ones_like(phases) if weights is None else weights
    k = np.arange(1, asked + 1)
    sums = w @ np.exp(-2j * np.pi * phases[:, None] * k)
    z2 = 2.0 / np.sum(w * w) * np.cumsum(np.abs(sums) ** 2)
    h = z2 - 4.0 * k + 4.0
    m = int(np.argmax(h)) + 1
    norm = np.sum(w) if weights is None else np.sum(w * w)
    c = sums[:m] / norm * 0.5 * (1.0 + np.cos(np.pi * k[:m] / (m + 1)))
    return c, m, h


def density(coeffs, x):
    k = np.arange(1, len(coeffs) + 1)
    return 1.0 + 2.0 * (np.cos(2 * np.pi * x[:, None] * k) @ coeffs.real
                        - np.sin(2 * np.pi * x[:, None] * k) @ coeffs.imag)


def selected_rows(raw: bytes, flags: dict):
    """(rows, weights or None, judged?) astropy's reading selects with these flags."""
    h = hdul_from_bytes(raw)
    ev = h["EVENTS"]
    n = len(ev.data)
    keep = np.ones(n, bool)
    judged = True
    if "--no-gti" not in flags:
        _, inside, edge = expected_rows(h)
        keep &= inside
        judged = not np.any(edge)
    pi = np.asarray(ev.data["PI"], np.float64) if "PI" in ev.columns.names else None
    if "--pi-range" in flags:
        lo, hi = (float(x) for x in flags["--pi-range"].split())
        keep &= (pi >= lo) & (pi < hi)
    if "--energy-kev" in flags:
        lo, hi = (float(x) for x in flags["--energy-kev"].split())
        kev = pi * NICER_KEV_PER_PI
        keep &= (kev >= lo) & (kev < hi)
    weights = None
    if "--weight-column" in flags:
        weights = np.asarray(ev.data[flags["--weight-column"]], np.float64)
        keep &= weights >= float(flags.get("--min-weight", 0.0))
    return np.flatnonzero(keep), weights, judged


def make_case(rng, base_raw: bytes, work: Path, k: int):
    ev, out = work / f"tp{k % 4}.fits", work / f"tp{k % 4}.txt"
    raw, flags, what, names = base_raw, {}, "unchanged", []
    r = rng.random()
    if r < 0.55:
        raw, what = mutate_table_file(base_raw, rng, ("EVENTS",), ("TIME", "PI", "START", "STOP"))
        names = [ev]
    elif r < 0.90:
        for _ in range(int(rng.integers(1, 3))):
            flag = list(FLAGS)[int(rng.integers(len(FLAGS)))]
            flags[flag] = FLAGS[flag][int(rng.integers(len(FLAGS[flag])))]
        what = " ".join(f"{f} {v}" if v else f for f, v in flags.items())
        names = list(flags) + [ev]
    else:
        op = int(rng.integers(3))
        what = ("--out on --events", "--out a directory", "--out on --par")[op]
        out = [ev, work / "adir", pp.NICER_PAR][op]
        if op == 1:
            out.mkdir(exist_ok=True)
        names = ["--out", out]
    ev.write_bytes(raw)
    argv = ["template", "--events", str(ev), "--par", str(pp.NICER_PAR), "--out", str(out),
            "--json"]
    for f, v in flags.items():
        argv += [f] + (v.split() if v else [])
    return argv, raw, flags, [ev, pp.NICER_PAR], names, out, what


def judge_ok(ref: Reference, raw, flags, inputs, before, out, stdout, tally: Tally):
    if [_sha(p) for p in inputs] != before:
        return "silently_wrong", "exit 0 and an input file was overwritten"
    try:
        summary = json.loads(stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return "silently_wrong", "exit 0 and --json output that is not JSON"
    try:
        got = read_harmonics(out)
    except Exception as exc:  # noqa: BLE001
        return "silently_wrong", f"the template file is not LCEmpiricalFourier: {exc}"
    try:
        rows, weights, judged = selected_rows(raw, flags)
    except Exception as exc:  # noqa: BLE001 -- accepted what astropy cannot interpret
        return "silently_wrong", f"accepted; astropy cannot select its photons: {type(exc).__name__}: {exc}"
    if not judged:
        tally.extra["template_not_judged_gti_edge"] += 1
        return "ran_ok", ""
    if summary.get("n_photons") != rows.size:
        return "silently_wrong", f"n_photons {summary.get('n_photons')}, astropy selects {rows.size}"
    grid = np.arange(GRID) / GRID
    peak = grid[int(np.argmax(density(got, grid)))]
    if abs(pp.wrapped(peak - float(summary.get("peak_phase", np.nan)))) > 1.5 / GRID:
        return "silently_wrong", f"peak_phase {summary.get('peak_phase')}, the file's peak {peak}"
    h = hdul_from_bytes(raw)
    times = astropy_times(h["EVENTS"], h[0], "TIME")
    obs = observatory(h)
    if obs is None:
        tally.extra["phases_not_pint_checked"] += 1
        return "ran_ok", ""
    if obs == "@" and times.scale != "tdb":
        times = times.tdb
    ph = ref.phases(pp.par_text(), times, obs, tally)
    if ph is None:
        return "ran_ok", ""
    frac = np.mod(ph[1][rows], 1.0)
    w = None if weights is None else weights[rows]
    asked = int(summary.get("n_harmonics_asked", 0))
    c, m, hval = expected_template(frac, w, asked)
    if len(got) != m:
        j = len(got)
        if not (1 <= j <= asked and abs(hval[j - 1] - hval[m - 1]) <= 1e-6 * max(1.0, abs(hval[m - 1]))):
            return "silently_wrong", f"{len(got)} harmonics, the H-test of PINT's phases picks {m}"
        c, _, _ = expected_template_m(frac, w, j)
    tol = 2 * np.pi * np.arange(1, len(c) + 1) * pp.PHASE_TOL_CYCLES + 1e-12
    off = np.abs(got - c)
    if np.any(off > tol):
        i = int(np.argmax(off / tol))
        return "silently_wrong", f"harmonic {i + 1}: {got[i]:.6g}, PINT's phases give {c[i]:.6g}"
    tally.extra["template_pint_checked"] += 1
    return "ran_ok", ""


def expected_template_m(phases, weights, m: int):
    """As `expected_template` with the harmonic count m given (an H-test tie)."""
    w = np.ones_like(phases) if weights is None else weights
    k = np.arange(1, m + 1)
    sums = w @ np.exp(-2j * np.pi * phases[:, None] * k)
    norm = np.sum(w) if weights is None else np.sum(w * w)
    return sums / norm * 0.5 * (1.0 + np.cos(np.pi * k / (m + 1))), m, None


def fuzz_template(n: int, rng, workdir: Path, timeout_s: float = 60.0,
                  pint_max: int = 150) -> Tally:
    base_raw = pp.nicer_cut(N_ROWS)
    ref = Reference(base_raw, pint_max)
    tally = Tally()
    work = workdir / "template"
    work.mkdir(exist_ok=True)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for k in range(n):
            argv, raw, flags, inputs, names, out, what = make_case(rng, base_raw, work, k)
            if out.is_file() and out not in inputs:
                out.unlink()
            before = [_sha(p) for p in inputs]
            rc, stdout, stderr, exc = run_xnav(argv, timeout_s)
            verdict = judge_exit(rc, stderr, exc, names, timeout_s)
            if verdict is None:
                verdict = judge_ok(ref, raw, flags, inputs, before, out, stdout, tally)
            tally.add(verdict[0], what, verdict[1])
    return tally
