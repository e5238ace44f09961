"""Benchmark: our SSB timing model (spin + binary) against PINT, offline.

For B1937+21 (isolated), J0437-4715 (DD) and J1012+5307 (ELL1) from the project catalogue,
evaluate the pulse phase at barycentric TDB epochs spread over one year (2027) with
`ephemeris.timing_model.TimingModel` and with PINT (`pint-pulsar`), and report the largest
phase difference, in nanoseconds of time (difference in cycles times the spin period). Also
reported per pulsar: the largest binary-delay difference, and the apparent frequency
(`frequency_hz`) against PINT's phase difference over +-10 s (which carries PINT's own ~0.2 ns
phase resolution, i.e. ~1e-8 Hz).

PINT holds TDB as a long-double MJD (spacing 0.3 ns at MJD 61000); that rounding is most of the
remaining phase difference (evaluating our model at PINT's rounded epochs shrinks it about 3x).

Offline set-up for PINT: astropy IERS/downloads off (`ephemeris.offline`), DE421 loaded from the
local skyfield-data kernel (`ephemeris.planets.de421_path()`) through PINT's `load_kernel`,
barycentric TOAs (observatory '@', TDB) so that only spin and binary delays enter, no BIPM
clock corrections, no planetary Shapiro delay, no DM. PINT gets the same .par values (the
timing fields written by our ParFile writer).

    python benchmarks/timing_model.py [--json] [--n-epochs N]
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from astropy.time import Time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.pulsars import get_pulsar  # noqa: E402
from ephemeris.timescales import MissionTime  # noqa: E402
from sim.truth.pint_offline import setup_pint_offline as setup_project_pint  # noqa: E402

PULSARS = ("B1937+21", "J0437-4715", "J1012+5307")
PINT_KEYS = ("PSR", "RAJ", "DECJ", "PMRA", "PMDEC", "PX", "POSEPOCH", "F0", "F1", "F2",
             "PEPOCH", "PHOFF", "BINARY", "PB", "PBDOT", "A1", "A1DOT", "TASC", "EPS1", "EPS2",
             "EPS1DOT", "EPS2DOT", "T0", "ECC", "EDOT", "OM", "OMDOT", "GAMMA", "M2", "SINI")
MJD_START = 61406.0        # 2027-01-01
SPAN_DAYS = 365.25
H_S = 10.0                 # half-step of the frequency comparison (s)


def pint_par_text(par) -> str:
    """Just the timing fields, no comments: what PINT is asked to model."""
    lines = [f"{k:<10} {par[k]}" for k in PINT_KEYS if k in par]
    lines += ["UNITS      TDB", "EPHEM      DE421", "PLANET_SHAPIRO N", "CLOCK      TT(TAI)",
              "DM         0.0"]
    return "\n".join(lines) + "\n"


def setup_pint_offline():
    """The project's offline PINT set-up, and no warnings in the benchmark's JSON output."""
    warnings.filterwarnings("ignore")
    setup_project_pint()


def epochs(n: int, seed: int = 2027):
    """n TDB epochs over one year: (integer MJD, day fraction), randomly placed, sorted."""
    rng = np.random.default_rng(seed)
    days = np.sort(rng.uniform(0.0, SPAN_DAYS, n))
    whole = np.floor(days)
    return (MJD_START + whole).astype(np.int64), days - whole


def compare(name: str, mjd_int, mjd_frac):
    # lazy: PINT is imported only after setup_pint_offline (its warnings and logging quietened)
    from pint.models import get_model
    from pint.toa import get_TOAs_array

    psr = get_pulsar(name)
    ours_model = psr.timing_model
    t = MissionTime.from_mjd(mjd_int, mjd_frac)
    t0 = time.perf_counter()
    k_ours, f_ours = ours_model.phase(t)
    ours_s = time.perf_counter() - t0

    model = get_model(io.StringIO(pint_par_text(psr.par)))
    times = Time(mjd_int.astype(np.float64), mjd_frac, format="mjd", scale="tdb")
    toas = get_TOAs_array(times, obs="@", scale="tdb", ephem="de421", include_bipm=False,
                          planets=False)
    t0 = time.perf_counter()
    ph = model.phase(toas, abs_phase=False)
    pint_s = time.perf_counter() - t0
    k_pint = np.asarray(ph.int.value, dtype=np.float64)
    f_pint = np.asarray(ph.frac.value, dtype=np.float64)
    # Compare the full phases: integer parts as exact integers, then the fractions.
    dk = k_ours.astype(np.float64) - k_pint
    dphase = dk + (f_ours - f_pint)
    err_ns = np.abs(dphase) * psr.period_s * 1e9
    delay_pint = model.delay(toas).to_value("s")
    delay_ours = ours_model.binary_delay_s(t)
    # Apparent frequency: PINT's phase difference over +-H_S (its d_phase_d_toa is a noisier
    # numerical derivative) against our frequency_hz.
    phases = []
    for sign in (1, -1):
        ts = Time(mjd_int.astype(np.float64), mjd_frac + sign * H_S / DAY_S, format="mjd",
                  scale="tdb")
        p = model.phase(get_TOAs_array(ts, obs="@", scale="tdb", ephem="de421",
                                       include_bipm=False, planets=False), abs_phase=False)
        phases.append((np.asarray(p.int.value, dtype=np.float64),
                       np.asarray(p.frac.value, dtype=np.float64)))
    freq_pint = ((phases[0][0] - phases[1][0]) + (phases[0][1] - phases[1][1])) / (2 * H_S)
    freq_ours = ours_model.frequency_hz(t)
    return {
        "max_phase_error_ns": float(err_ns.max()),
        "rms_phase_error_ns": float(np.sqrt(np.mean(err_ns ** 2))),
        "max_integer_cycle_mismatch": int(np.max(np.abs(dk + np.rint(f_ours - f_pint)))),
        "max_delay_difference_ns": float(np.max(np.abs(delay_ours - delay_pint)) * 1e9),
        "max_frequency_difference_hz": float(np.max(np.abs(freq_ours - freq_pint))),
        "binary": ours_model.binary.name if ours_model.binary else "isolated",
        "ours_us_per_epoch": ours_s / len(t.sec) * 1e6,
        "pint_us_per_epoch": pint_s / len(t.sec) * 1e6,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--n-epochs", type=int, default=2000)
    args = parser.parse_args(argv)
    setup_pint_offline()
    mjd_int, mjd_frac = epochs(args.n_epochs)
    per = {name: compare(name, mjd_int, mjd_frac) for name in PULSARS}
    result = {
        "max_phase_error_ns": max(r["max_phase_error_ns"] for r in per.values()),
        "n_epochs": args.n_epochs,
        "span": f"MJD {MJD_START:.0f} + {SPAN_DAYS} d (TDB, barycentric)",
        "pulsars": per,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"SSB timing model vs PINT, {args.n_epochs} barycentric TDB epochs over one year")
        for name, r in per.items():
            print(f"  {name:<11} {r['binary']:<8} max {r['max_phase_error_ns']:.3g} ns, "
                  f"rms {r['rms_phase_error_ns']:.3g} ns, delay diff "
                  f"{r['max_delay_difference_ns']:.3g} ns, frequency diff "
                  f"{r['max_frequency_difference_hz']:.2g} Hz, cycle mismatch "
                  f"{r['max_integer_cycle_mismatch']}")
        print(f"max_phase_error_ns = {result['max_phase_error_ns']:.3g} (limit 20)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
