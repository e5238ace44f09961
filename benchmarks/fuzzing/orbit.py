"""Spacecraft orbit files (`sim.formats.orbit.read_orbit`), in process: mutated copies of the
real Fermi FT2 file (first rows) and of an FPorbit table made from it (TIME, X, Y, Z in km, as
NICER writes them).

Oracles for an accepted file:
- times: the sample epochs equal astropy's reading of the header (`fitsmut.astropy_seconds`)
  to 1e-6 s, for the rows the reader kept;
- physics: the interpolated positions at the midpoints between samples lie between the Earth's
  surface (6.357e6 m, its polar radius) and the Earth's Hill sphere (1.5e9 m) -- the file is an
  Earth orbiter's, centred on the Earth -- and the speed from finite differences of positions is
  below the escape speed at the surface (11.2 km/s) plus 10 %: no bound Earth orbit is faster.
A refusal is a FormatError (InputError) with one line naming the file.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from astropy.io import fits

from benchmarks.fuzzing.fitsmut import (astropy_seconds, hdul_from_bytes, mission_seconds,
                                        mutate_table_file, to_bytes)
from benchmarks.fuzzing.outcomes import Tally
from ephemeris.errors import InputError
from sim.formats.orbit import read_orbit

ROOT = Path(__file__).resolve().parents[2]
FT2 = ROOT / "tests/data/real/lat_spacecraft_weekly_w323_p202_v001.fits"
N_ROWS = 60
R_MIN_M = 6.357e6
R_MAX_M = 1.5e9
V_MAX_MPS = 11.2e3 * 1.1
TIME_TOL_S = 1e-6


def base_files() -> list[bytes]:
    with fits.open(FT2, memmap=False) as src:
        sc = src["SC_DATA"]
        cols = [c for c in sc.columns if c.name in ("START", "STOP", "SC_POSITION")]
        data = fits.BinTableHDU.from_columns(cols).data[:N_ROWS]
        ft2 = fits.HDUList([fits.PrimaryHDU(header=src[0].header),
                            fits.BinTableHDU(data, header=sc.header, name="SC_DATA")])
        r_km = np.asarray(data["SC_POSITION"], np.float64) / 1e3
        fp_cols = [fits.Column("TIME", "D", unit="s", array=data["START"])]
        fp_cols += [fits.Column(n, "D", unit="km", array=r_km[:, i]) for i, n in enumerate("XYZ")]
        fp = fits.BinTableHDU.from_columns(fp_cols, name="ORBIT")
        for key in ("MJDREFI", "MJDREFF", "TIMEZERO", "TIMEUNIT", "TIMESYS", "TIMEREF"):
            if key in sc.header:
                fp.header[key] = sc.header[key]
        fp.header.setdefault("TIMEREF", "LOCAL")
        fporbit = fits.HDUList([fits.PrimaryHDU(), fp])
    return [to_bytes(ft2), to_bytes(fporbit)]


def physics_wrong(orbit) -> str:
    """'' when the interpolated orbit is an Earth orbiter's (see module), else why not."""
    x = np.asarray(orbit._x)
    covered = np.diff(x) <= 2 * orbit.max_gap_s          # midpoints outside a data gap
    mid_x = ((x[:-1] + x[1:]) / 2)[covered]
    if len(mid_x) < 2:
        return ""
    r = orbit.position_m(orbit._t0 + mid_x)
    radius = np.linalg.norm(r, axis=1)
    if not np.all(np.isfinite(radius)) or radius.min() < R_MIN_M or radius.max() > R_MAX_M:
        return f"radius {radius.min():.4g}..{radius.max():.4g} m outside [{R_MIN_M:g}, {R_MAX_M:g}]"
    speed = np.linalg.norm(np.diff(r, axis=0), axis=1) / np.diff(mid_x)
    if speed.max() > V_MAX_MPS:
        return f"speed {speed.max():.4g} m/s above {V_MAX_MPS:g}"
    return ""


def judge(path: Path, raw: bytes, reader=read_orbit):
    try:
        orbit = reader(path)
    except InputError as exc:
        if "\n" in str(exc).strip() or str(path) not in str(exc):
            return "traceback", f"refusal not one line naming the file: {exc}"
        return "clear_error", ""
    except Exception as exc:  # noqa: BLE001
        return "traceback", f"{type(exc).__name__}: {exc}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hdul = hdul_from_bytes(raw)
            hdu = next(h for h in hdul[1:] if h.name.upper() in ("SC_DATA", "ORBIT"))
            want = astropy_seconds(hdu, hdul[0], "START" if hdu.name.upper() == "SC_DATA"
                                   else "TIME")
    except Exception as exc:  # noqa: BLE001
        return "silently_wrong", f"accepted; astropy cannot interpret it: {type(exc).__name__}: {exc}"
    have = mission_seconds(orbit.times)
    near = np.min(np.abs(have[:, None] - want[None, :]), axis=1) if len(want) else have
    if not np.all(near <= TIME_TOL_S):
        return "silently_wrong", f"sample epochs differ from astropy's by up to {near.max():.3g} s"
    try:
        why = physics_wrong(orbit)
    except InputError as exc:
        return "silently_wrong", f"accepted, then refuses its own sample midpoints: {exc}"
    except Exception as exc:  # noqa: BLE001
        return "traceback", f"{type(exc).__name__}: {exc}"
    return ("silently_wrong", why) if why else ("ran_ok", "")


def fuzz_orbits(n: int, rng, workdir: Path, reader=read_orbit) -> Tally:
    bases = base_files()
    tally = Tally()
    path = workdir / "fuzz_orbit.fits"
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for i in range(n):
            raw, what = mutate_table_file(bases[i % len(bases)], rng, ("SC_DATA", "ORBIT"),
                                          ("START", "SC_POSITION", "TIME", "X", "Y", "Z"))
            path.write_bytes(raw)
            cls, why = judge(path, raw, reader)
            tally.add(cls, f"{('FT2', 'FPorbit')[i % 2]} {what}", why)
    return tally
