"""The truth's SSB pulse phase and pulsar direction from PINT (an implementation independent of
`ephemeris.timing_model`), tabulated and cached on disk.

What PINT models here: the shipped .par file (`ephemeris/data/pulsars/*.par`) with its full
semantics as PINT reads it - spin F0..Fn, PEPOCH, PHOFF, binary (ELL1, DD, ...), astrometry with
proper motion and parallax - evaluated at barycentric (observatory '@'), infinite-frequency TDB
TOAs, so the phase is the pulsar's phase at the SSB (spin + binary; no solar-system delays: those
belong to the craft-to-SSB transfer, which uses `direction_icrf(t)` and the true distance).

The table: the span is cut into segments of L seconds (1 day; a binary: the largest 86400/2^m s
not above PB/4). PINT evaluates the phase at 16 equal steps per segment (shared segment ends);
per segment we store the PINT phase at its start (int cycles + fraction), a mean frequency, and a
least-squares Chebyshev series of degree 10 of the remainder. The node epochs are read back from
PINT's own long-double TDB (`tdbld`), so the series fits PINT's phase at exactly the epochs PINT
used. Measured against PINT at 60 random off-grid epochs per pulsar over a 280-day cruise:
at most 0.15 ns (0.24 ns including PINT's own long-double epoch rounding), tests/test_pint_truth.py.
Cold build, default cruise (3 pulsars, the ground's year of TOAs plus 280 d: 33 blocks): about
8 s CPU incl. importing PINT (a whole world build: 14 s cold, 4.7 s warm).

Cache: one .npz per (pulsar, 64-day block aligned on MJD multiples of 64), keyed by a SHA-256 of
the PINT par text, the block, the table layout and the PINT version, in
`$XNAV_CACHE_DIR/truth_phase` (default `~/.cache/xnav`); runs of any length over the same dates
share blocks.

Project-only .par keys (TYPE, DIST_KPC, X*, POSERR_MAS, SIGMAZ) are removed before PINT sees the
file; any other key PINT does not know is refused by name (file, line, key).
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np

import ephemeris
from ephemeris.errors import DataMissing, InputError
from ephemeris.timescales import MissionTime
from sim.truth.disk_cache import announce_build, cache_root
from sim.truth.pint_offline import setup_pint_offline  # noqa: F401 (re-exported)

PROJECT_ONLY_KEYS = ("TYPE", "DIST_KPC", "XFLUX", "XPULSEDFRAC", "XWIDTH_MS", "XDUTY",
                     "POSERR_MAS", "SIGMAZ")
# No planetary Shapiro delay and no clock chain: irrelevant at the SSB, and offline.
PINT_SETTINGS = ("PLANET_SHAPIRO N", "CLOCK TT(TAI)")
TABLE_FORMAT = 2
DEGREE = 10
STEPS_PER_SEGMENT = 16
DAY_S_INT = 86_400
MJD_J2000_TDB = 51544.5          # MissionTime zero (J2000.0 TDB) as an MJD
DIRECTION_STEP_DAYS = 1.0
BLOCK_DAYS = 64               # cache granule (days, aligned on MJD multiples)


class PintParError(InputError):
    """A .par line PINT cannot take (says file, line and key)."""



def pint_par_text(par_path) -> str:
    """The .par file as PINT is to read it: comments and project-only keys removed."""
    lines = []
    for raw in Path(par_path).read_text().splitlines():
        body = raw.split("#", 1)[0].strip()
        if not body or body.split()[0].upper() in PROJECT_ONLY_KEYS:
            continue
        lines.append(body)
    return "\n".join(lines + list(PINT_SETTINGS)) + "\n"


def load_pint_model(par_path):
    """PINT TimingModel of a shipped .par file; refuses keys PINT ignored, by name."""
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.models import get_model

    setup_pint_offline()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = get_model(io.StringIO(pint_par_text(par_path)))
    known = set(model.params) | {"BINARY", "UNITS", "EPHEM", "CLOCK", "PLANET_SHAPIRO"}
    for lineno, raw in enumerate(Path(par_path).read_text().splitlines(), start=1):
        body = raw.split("#", 1)[0].split()
        if not body or body[0].upper() in PROJECT_ONLY_KEYS:
            continue
        key = body[0].upper()
        if key not in known and not _has_alias(model, key):
            raise PintParError(f"{par_path}:{lineno}: key {key} is not understood by PINT")
    return model


def _has_alias(model, key) -> bool:
    try:
        model.match_param_aliases(key)
        return True
    except (ValueError, KeyError, AttributeError):
        return False


def barycentric_toas(mjd_int, mjd_frac):
    """PINT TOAs at the SSB (observatory '@'), TDB, infinite frequency, DE421."""
    from astropy.time import Time  # lazy: astropy.time ~0.25 s at import, only here
    # lazy: PINT costs ~1.4 s at import; only this ground-side path needs it
    from pint.toa import get_TOAs_array

    times = Time(np.asarray(mjd_int, dtype=np.float64), np.asarray(mjd_frac, dtype=np.float64),
                 format="mjd", scale="tdb")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return get_TOAs_array(times, obs="@", scale="tdb", ephem="de421", include_bipm=False,
                              planets=False)


def grid_toas(mjd_int, mjd_frac):
    """Barycentric TOAs at many epochs without PINT's per-TOA Python set-up (about 2.5 ms per
    TOA): one honest TOA is replicated and its TDB epoch columns (`tdbld`, `mjd_float`, the only
    time columns PINT's spin, binary and glitch components read) are overwritten. The builder
    checks the result against honest TOAs (`check_grid_toas`)."""
    mjd_int = np.asarray(mjd_int, dtype=np.int64)
    mjd_frac = np.asarray(mjd_frac, dtype=np.float64)
    seed = barycentric_toas(mjd_int[:1], mjd_frac[:1])
    toas = seed[np.zeros(len(mjd_int), dtype=np.int64)]
    tdbld = mjd_int.astype(np.longdouble) + mjd_frac.astype(np.longdouble)
    toas.table["tdbld"] = tdbld
    toas.table["mjd_float"] = tdbld.astype(np.float64)
    return toas


def check_grid_toas(model, mjd_int, mjd_frac, tol_cycles: float) -> None:
    """Phases from `grid_toas` must equal those from honest TOAs at a few of the epochs."""
    pick = np.unique(np.linspace(0, len(mjd_int) - 1, 5).astype(np.int64))
    c1, f1 = pint_phase(model, grid_toas(np.asarray(mjd_int)[pick], np.asarray(mjd_frac)[pick]))
    honest = barycentric_toas(np.asarray(mjd_int)[pick], np.asarray(mjd_frac)[pick])
    c2, f2 = pint_phase(model, honest)
    # honest TOAs round the epoch to PINT's long double: compare at the same epochs
    c3, f3 = pint_phase(model, grid_toas(*_split_ld(honest.table["tdbld"])))
    err = np.abs((c3 - c2) + (f3 - f2))
    if np.any(err > tol_cycles) or np.any(np.abs((c1 - c2) + (f1 - f2)) > 1e-3):
        raise RuntimeError(f"PINT grid TOAs disagree with honest TOAs by {err.max():.3g} cycles: "
                           "this PINT version reads other time columns")


def _split_ld(tdbld):
    t = np.asarray(tdbld, dtype=np.longdouble)
    day = np.floor(t)
    return day.astype(np.int64), (t - day).astype(np.float64)


def pint_phase(model, toas):
    """PINT phase at the TOAs: (int64 cycles, float64 fraction in [-0.5, 0.5))."""
    ph = model.phase(toas, abs_phase=False)
    return (np.asarray(ph.int.value, dtype=np.longdouble).astype(np.int64),
            np.asarray(ph.frac.value, dtype=np.float64))


def tdbld_to_mission(tdbld) -> MissionTime:
    """PINT's long-double TDB MJD -> MissionTime, exactly to ~1e-14 s."""
    t = np.asarray(tdbld, dtype=np.longdouble)
    day = np.floor(t)
    sec = (t - day) * np.longdouble(DAY_S_INT)
    whole = np.floor(sec)
    days_since = (day - np.longdouble(MJD_J2000_TDB + 0.5)).astype(np.int64)  # J2000 = MJD 51544.5
    return MissionTime(days_since * DAY_S_INT + 43_200 + whole.astype(np.int64),
                       (sec - whole).astype(np.float64))


def segment_seconds(model) -> int:
    """Segment length: 1 day, or for a binary the largest 86400/2^m s not above PB/4."""
    pb = getattr(model, "PB", None)
    if pb is None or pb.value is None:
        return DAY_S_INT
    limit = float(pb.value) * DAY_S_INT / 4.0
    seg = DAY_S_INT
    while seg > limit and seg % 2 == 0:
        seg //= 2
    return seg


def _cheb_fit_matrix(x_s, seg_s: int):
    u = 2.0 * np.asarray(x_s) / seg_s - 1.0
    return np.polynomial.chebyshev.chebvander(u, DEGREE)


def build_table_arrays(model, mjd0: int, n_seg: int, seg_s: int) -> dict:
    """PINT phases on the node grid -> per-segment (int0, frac0, freq, Chebyshev coefficients)."""
    step_s = seg_s / STEPS_PER_SEGMENT
    k = np.arange(n_seg * STEPS_PER_SEGMENT + 1)
    off_s = k * step_s
    mjd_i, mjd_f = mjd0 + (off_s // DAY_S_INT).astype(np.int64), (off_s % DAY_S_INT) / DAY_S_INT
    check_grid_toas(model, mjd_i, mjd_f, tol_cycles=2e-10 * float(model.F0.value))   # 0.2 ns
    toas = grid_toas(mjd_i, mjd_f)
    cyc, frac = pint_phase(model, toas)
    tdbld = np.asarray(toas.table["tdbld"], dtype=np.longdouble)
    x_all = ((tdbld - np.longdouble(mjd0)) * np.longdouble(DAY_S_INT)).astype(np.float64)
    n = STEPS_PER_SEGMENT
    idx = np.arange(n_seg)[:, None] * n + np.arange(n + 1)[None, :]      # (n_seg, n+1)
    c0, f0 = cyc[idx[:, 0]], frac[idx[:, 0]]
    rel = (cyc[idx] - c0[:, None]).astype(np.float64) + (frac[idx] - f0[:, None])
    x = x_all[idx] - (np.arange(n_seg) * seg_s)[:, None]                 # seconds in segment
    freq = rel[:, -1] / x[:, -1]
    rem = rel - freq[:, None] * x
    coef = np.empty((n_seg, DEGREE + 1))
    fit_rms = np.empty(n_seg)
    x_nominal = np.arange(n + 1) * (seg_s / n)
    same = np.all(np.abs(x - x_nominal[None, :]) < 1e-13, axis=1)
    a = _cheb_fit_matrix(x_nominal, seg_s)
    coef[same] = rem[same] @ np.linalg.pinv(a).T      # exact node epochs: one shared fit matrix
    fit_rms[same] = np.sqrt(np.mean((coef[same] @ a.T - rem[same]) ** 2, axis=1))
    for s in np.flatnonzero(~same):   # PINT rounded these node epochs: own least squares
        a_s = _cheb_fit_matrix(x[s], seg_s)
        coef[s], *_ = np.linalg.lstsq(a_s, rem[s], rcond=None)
        fit_rms[s] = np.sqrt(np.mean((a_s @ coef[s] - rem[s]) ** 2))
    return {"int0": c0.astype(np.int64), "frac0": f0, "freq": freq, "coef": coef, "fit_rms_cycles": fit_rms}


class PintPhaseTable:
    """PINT's SSB phase of one pulsar over a span, as a piecewise Chebyshev table.

    Same interface as `ephemeris.timing_model.TimingModel` for what the photon generator uses:
    `phase(t) -> (int64 cycles, float64 fraction in [-0.5, 0.5))` and `frequency_hz(t)`, t a
    MissionTime (TDB at the SSB). Also `direction_icrf(t)`: PINT's SSB->pulsar unit vector with
    proper motion (and parallax-distance space motion), linear between daily nodes.
    """

    def __init__(self, name: str, mjd0: int, seg_s: int, arrays: dict):
        self.name = name
        self.mjd0 = int(mjd0)
        self.seg_s = int(seg_s)
        self.t0 = MissionTime((self.mjd0 - 51545) * DAY_S_INT + 43_200, 0.0)
        self.int0 = np.asarray(arrays["int0"], dtype=np.int64)
        self.frac0 = np.asarray(arrays["frac0"], dtype=np.float64)
        self.freq = np.asarray(arrays["freq"], dtype=np.float64)
        self.coef = np.asarray(arrays["coef"], dtype=np.float64)
        self.fit_rms_cycles = np.asarray(arrays["fit_rms_cycles"], dtype=np.float64)
        self.dir_days = np.asarray(arrays["dir_days"], dtype=np.float64)
        self.dir_icrf = np.asarray(arrays["dir_icrf"], dtype=np.float64)
        self.n_seg = len(self.int0)
        self.t_end = self.t0 + float(self.n_seg * self.seg_s)

    def _locate(self, t: MissionTime):
        n, f = t.diff_parts(self.t0)
        n = np.asarray(n, dtype=np.int64)
        i = np.floor_divide(n, self.seg_s)
        if np.any(i < 0) or np.any((i >= self.n_seg) & ~((i == self.n_seg) & (n % self.seg_s == 0)
                                                         & (f == 0))):
            raise ValueError(f"PintPhaseTable {self.name}: epoch outside the table span "
                             f"{self.t0!r} .. {self.t_end!r}")
        i = np.minimum(i, self.n_seg - 1)
        x = (n - i * self.seg_s).astype(np.float64) + np.asarray(f, dtype=np.float64)
        return i, x

    def phase(self, t: MissionTime):
        i, x = self._locate(t)
        u = 2.0 * x / self.seg_s - 1.0
        rem = _chebval_rows(u, self.coef[i])
        tot = self.frac0[i] + (self.freq[i] * x + rem)
        whole = np.floor(tot + 0.5)
        return self.int0[i] + whole.astype(np.int64), tot - whole

    def frequency_hz(self, t: MissionTime):
        i, x = self._locate(t)
        u = 2.0 * x / self.seg_s - 1.0
        d = np.polynomial.chebyshev.chebder(self.coef[i], axis=-1)
        return self.freq[i] + _chebval_rows(u, d) * (2.0 / self.seg_s)

    def direction_icrf(self, t) -> np.ndarray:
        """Unit vector SSB -> pulsar at TDB epoch(s) t (MissionTime or float s since J2000)."""
        ts = t.to_seconds() if isinstance(t, MissionTime) else np.asarray(t, dtype=np.float64)
        days = (ts - float(self.t0.to_seconds())) / DAY_S_INT
        v = np.stack([np.interp(days, self.dir_days, self.dir_icrf[:, j]) for j in range(3)], -1)
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _chebval_rows(u, coef):
    """Chebyshev series with one coefficient row per point (Clenshaw, vectorised)."""
    u = np.asarray(u, dtype=np.float64)
    b1 = np.zeros_like(u)
    b2 = np.zeros_like(u)
    for j in range(coef.shape[-1] - 1, 0, -1):
        b1, b2 = 2.0 * u * b1 - b2 + coef[..., j], b1
    return u * b1 - b2 + coef[..., 0]


def _directions(model, mjd0: int, n_days: int):
    from astropy.time import Time  # lazy: astropy.time ~0.25 s at import, only here

    days = np.arange(n_days + 1, dtype=np.float64) * DIRECTION_STEP_DAYS
    epochs = Time(mjd0 + days, format="mjd", scale="tdb")
    xyz = np.asarray(model.ssb_to_psb_xyz_ICRS(epoch=epochs.mjd), dtype=np.float64)
    return days, xyz.reshape(-1, 3)


def cache_dir() -> Path:
    return cache_root() / "truth_phase"


def table_key(par_text: str, mjd0: int, n_seg: int, seg_s: int) -> str:
    h = hashlib.sha256()
    # the installed PINT's version without importing PINT (3 s): a warm run never imports it
    for part in (par_text, mjd0, n_seg, seg_s, DEGREE, STEPS_PER_SEGMENT, DIRECTION_STEP_DAYS,
                 TABLE_FORMAT, version("pint-pulsar")):
        h.update(repr(part).encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def truth_phase_table(par_path, t_start: MissionTime, t_end: MissionTime,
                      use_cache: bool = True) -> PintPhaseTable:
    """The PINT phase table of the pulsar in `par_path` covering [t_start, t_end] (TDB, SSB).

    Built from blocks of BLOCK_DAYS days aligned on MJDs divisible by BLOCK_DAYS, each cached on
    its own, so runs of any length over the same dates share them."""
    par_text = pint_par_text(par_path)
    name = Path(par_path).stem
    mjd_s, _ = t_start.to_mjd_parts()
    mjd_e, frac_e = t_end.to_mjd_parts()
    last_day = int(mjd_e) + (1 if float(frac_e) > 0 else 0)        # exclusive end (MJD)
    first_block = (int(mjd_s) // BLOCK_DAYS) * BLOCK_DAYS
    seg_s = _segment_from_text(par_text)
    loader = _BlockLoader(par_path, par_text, name, seg_s, use_cache)
    blocks = [loader.block(m) for m in range(first_block, last_day, BLOCK_DAYS)]
    arrays = {k: np.concatenate([b[k] for b in blocks])
              for k in ("int0", "frac0", "freq", "coef", "fit_rms_cycles")}
    # daily direction nodes: each block has BLOCK_DAYS + 1, the shared ends once
    arrays["dir_icrf"] = np.concatenate([blocks[0]["dir_icrf"]]
                                        + [b["dir_icrf"][1:] for b in blocks[1:]])
    arrays["dir_days"] = np.arange(len(arrays["dir_icrf"]), dtype=np.float64) * DIRECTION_STEP_DAYS
    return PintPhaseTable(name, first_block, seg_s, arrays)


class _BlockLoader:
    """One pulsar's table blocks: from the cache, or built by PINT (its model loaded once)."""

    def __init__(self, par_path, par_text: str, name: str, seg_s: int, use_cache: bool):
        self.par_path, self.par_text, self.name = par_path, par_text, name
        self.seg_s, self.use_cache, self.model = seg_s, use_cache, None

    def block(self, mjd0: int) -> dict:
        n_seg = BLOCK_DAYS * (DAY_S_INT // self.seg_s)
        path = cache_dir() / f"{self.name}_{table_key(self.par_text, mjd0, n_seg, self.seg_s)}.npz"
        if self.use_cache and path.is_file():
            with np.load(path) as data:
                return dict(data)
        if self.model is None:
            announce_build(f"building the PINT truth phase of {self.name} from MJD {mjd0}",
                           cache_dir())
            self.model = load_pint_model(self.par_path)
            if segment_seconds(self.model) != self.seg_s:
                raise RuntimeError(f"{self.par_path}: segment length from the text {self.seg_s} s "
                                   f"differs from PINT's PB ({segment_seconds(self.model)} s)")
        arrays = build_table_arrays(self.model, mjd0, n_seg, self.seg_s)
        arrays["dir_days"], arrays["dir_icrf"] = _directions(self.model, mjd0, BLOCK_DAYS)
        if self.use_cache:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".tmp{os.getpid()}.npz")
            np.savez(tmp, **arrays)
            os.replace(tmp, path)
        return arrays


def _segment_from_text(par_text: str) -> int:
    """Segment length from the PB line (so a warm run needs no PINT model at all)."""
    for line in par_text.splitlines():
        tok = line.split()
        if tok and tok[0].upper() == "PB":
            limit = float(tok[1].replace("D", "E")) * DAY_S_INT / 4.0
            seg = DAY_S_INT
            while seg > limit and seg % 2 == 0:
                seg //= 2
            return seg
    return DAY_S_INT


def catalogue_par_path(name: str) -> Path:
    """The shipped .par file of a catalogue pulsar."""
    path = Path(ephemeris.__file__).parent / "data" / "pulsars" / f"{name}.par"
    if not path.is_file():
        raise DataMissing(f"no shipped .par file for pulsar {name!r} ({path.name})")
    return path


class NoisyTruth:
    """A PINT phase table with a `sim.truth.pulsars.PulsarTruth` realisation on top: red timing
    noise and glitches (`extra_phase_cycles`, `extra_frequency_hz`) added to PINT's phase."""

    def __init__(self, table: PintPhaseTable, noise):
        self.table = table
        self.noise = noise
        self.pulsar = noise.pulsar
        self.t_start_s, self.t_end_s = noise.t_start_s, noise.t_end_s
        self.glitches = noise.glitches

    def ground_model(self, fit_epoch: MissionTime, rng=None):
        """A truth-state upload (`[uploads] source = "truth_state"`): the catalogue model with
        the noise's phase and frequency state at `fit_epoch` (`PulsarTruth.ground_model`); it
        does not know PINT's departure from the catalogue model (nanoseconds)."""
        return self.noise.ground_model(fit_epoch, rng)

    def phase(self, t: MissionTime):
        cyc, frac = self.table.phase(t)
        tot = frac + self.noise.extra_phase_cycles(t.to_seconds())
        whole = np.floor(tot + 0.5)
        return cyc + whole.astype(np.int64), tot - whole

    def frequency_hz(self, t: MissionTime):
        return self.table.frequency_hz(t) + self.noise.extra_frequency_hz(t.to_seconds())

    def direction_icrf(self, t):
        return self.table.direction_icrf(t)
