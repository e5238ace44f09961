"""Onboard ephemeris: the compact Chebyshev product flight code evaluates with numpy alone.

SSB positions (m) and velocities (m/s), ICRF, TDB, of `GRAVITY_BODIES` over the mission window
2026-01-01 .. 2032-01-01 TDB, from the table `ephemeris.build_onboard` fits to DE421. Earth and
Moon are formed from the stored Earth-Moon barycentre and geocentric Moon with DE421's mass ratio.

Three kinds of call:
- `posvel(body, t)`: ground and flight convenience, vectorised over MissionTime or float TDB
  seconds since J2000; raises `TimeRangeError` outside the window.
- `positions_into(t_s, out)` and `posvel_into(t_s, r_out, v_out)`: the propagator's inner loop;
  they write into the caller's arrays, allocate no arrays and return a status (0 OK,
  `STATUS_OUTSIDE_WINDOW` for an epoch outside the window or not finite, `STATUS_BAD_OUTPUT`
  for output arrays of the wrong shape) instead of raising.
- `node_evaluator(M).positions_into(t_nodes, out)`: every body at the M nodes of a propagator
  segment in one vectorised pass, same statuses, preallocated work arrays.

The single-epoch paths run Clenshaw's recurrence on Python floats: for degrees up to 13 that is
several times faster than numpy calls on arrays of a dozen elements (measured by
`benchmarks/ephemeris.py`).
"""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np

from ephemeris.errors import DataError, DataMissing
from ephemeris.onboard_nodes import (STATUS_BAD_OUTPUT, STATUS_OK,  # noqa: F401 (re-exported)
                                     STATUS_OUTSIDE_WINDOW, NodeEvaluator)
from ephemeris.planets import GRAVITY_BODIES
from ephemeris.timescales import MissionTime, TimeRangeError

FORMAT_VERSION = 1
DEFAULT_PATH = Path(__file__).parent / "data" / "onboard_de421_2026_2032.npz"
BUILD_COMMAND = "python -m ephemeris.build_onboard"

_SERIES = ("sun", "mercury", "venus", "emb", "moon_geo", "mars", "jupiter", "saturn", "uranus",
           "neptune", "pluto")
_REQUIRED = ("format_version", "bodies", "gm_m3s2", "series", "window_s", "grid_origin_s",
             "emrat", "seg_len_s", "digest") + tuple(f"coef_{s}" for s in _SERIES)
_VECTOR_CHUNK = 8192


class OnboardEphemerisFileError(DataError, ValueError):
    """The onboard ephemeris file is missing, unreadable or not a valid product."""


class OnboardEphemerisFileMissing(OnboardEphemerisFileError, DataMissing):
    """The onboard ephemeris file does not exist."""


def content_digest(arrays: dict) -> str:
    """SHA-256 over every array except the digest itself (names, dtypes, shapes and bytes).

    The builder (`ephemeris.build_onboard`) writes it, the flight reader checks it.
    """
    h = hashlib.sha256()
    for key in sorted(k for k in arrays if k != "digest"):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype.str).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _file_error(path, reason, missing=False):
    cls = OnboardEphemerisFileMissing if missing else OnboardEphemerisFileError
    return cls(f"onboard ephemeris file {path}: {reason}; recreate it with `{BUILD_COMMAND}`")


def _read_arrays(path: Path) -> dict:
    if not path.is_file():
        raise _file_error(path, "not found", missing=True)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise _file_error(path, f"unreadable ({type(exc).__name__}: {exc})") from exc
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        raise _file_error(path, f"missing entries {', '.join(missing)}")
    if int(arrays["format_version"]) != FORMAT_VERSION:
        raise _file_error(path, f"format version {int(arrays['format_version'])}, "
                                f"this reader needs {FORMAT_VERSION}")
    if content_digest(arrays) != str(arrays["digest"]):
        raise _file_error(path, "content digest mismatch (file corrupted or edited)")
    return arrays


class _Series:
    """One stored Chebyshev series: equal segments from `origin_s`, coefficients (nseg, 3, n)."""

    __slots__ = ("name", "origin_s", "seg_len_s", "nseg", "coef", "dcoef", "rows", "drows",
                 "n", "scale")

    def __init__(self, name, origin_s, seg_len_s, coef):
        self.name = name
        self.origin_s = float(origin_s)
        self.seg_len_s = float(seg_len_s)
        self.coef = np.ascontiguousarray(coef, dtype=np.float64)
        self.nseg, _, self.n = self.coef.shape
        self.scale = 2.0 / self.seg_len_s          # d(x)/dt
        # derivative series in x (degree n-2), scaled to m/s, for the vector path
        self.dcoef = np.ascontiguousarray(
            np.polynomial.chebyshev.chebder(self.coef, axis=2) * self.scale)
        # Python-float copies for the single-epoch Clenshaw loops: per segment, one tuple per
        # coefficient index, highest first; `drows` pairs position and derivative coefficients
        # (the derivative series padded with a zero to the same length).
        padded = np.concatenate([self.dcoef, np.zeros((self.nseg, 3, 1))], axis=2)
        both = np.concatenate([self.coef, padded], axis=1)         # (nseg, 6, n)
        self.rows = [list(map(tuple, seg.T[::-1].tolist())) for seg in self.coef]
        self.drows = [list(map(tuple, seg.T[::-1].tolist())) for seg in both]

    def segment(self, t_s: float):
        """(segment index, normalised time x in [-1, 1]) of one epoch inside the covered span."""
        i = int((t_s - self.origin_s) / self.seg_len_s)
        if i >= self.nseg:
            i = self.nseg - 1
        elif i < 0:
            i = 0
        mid = self.origin_s + (i + 0.5) * self.seg_len_s
        return i, (t_s - mid) * self.scale

    def pos(self, t_s: float):
        """(x, y, z) in m at one epoch: Clenshaw recurrence on Python floats."""
        i, x = self.segment(t_s)
        x2 = x + x
        bx = by = bz = bx2 = by2 = bz2 = 0.0
        terms = self.rows[i]
        for cx, cy, cz in terms[:-1]:
            bx, bx2 = x2 * bx - bx2 + cx, bx
            by, by2 = x2 * by - by2 + cy, by
            bz, bz2 = x2 * bz - bz2 + cz, bz
        cx, cy, cz = terms[-1]
        return x * bx - bx2 + cx, x * by - by2 + cy, x * bz - bz2 + cz

    def posvel(self, t_s: float):
        """(x, y, z, vx, vy, vz) in m and m/s at one epoch (position and derivative series)."""
        i, x = self.segment(t_s)
        x2 = x + x
        bx = by = bz = bx2 = by2 = bz2 = 0.0
        ux = uy = uz = ux2 = uy2 = uz2 = 0.0
        terms = self.drows[i]
        for cx, cy, cz, dx, dy, dz in terms[:-1]:
            bx, bx2 = x2 * bx - bx2 + cx, bx
            by, by2 = x2 * by - by2 + cy, by
            bz, bz2 = x2 * bz - bz2 + cz, bz
            ux, ux2 = x2 * ux - ux2 + dx, ux
            uy, uy2 = x2 * uy - uy2 + dy, uy
            uz, uz2 = x2 * uz - uz2 + dz, uz
        cx, cy, cz, dx, dy, dz = terms[-1]
        return (x * bx - bx2 + cx, x * by - by2 + cy, x * bz - bz2 + cz,
                x * ux - ux2 + dx, x * uy - uy2 + dy, x * uz - uz2 + dz)

    def posvel_vec(self, t_s: np.ndarray, with_velocity: bool = True):
        """Positions (N, 3) and velocities (N, 3) at epochs `t_s` (N,), all inside the span."""
        i = np.floor((t_s - self.origin_s) / self.seg_len_s).astype(np.int64)
        np.clip(i, 0, self.nseg - 1, out=i)
        x = (t_s - (self.origin_s + (i + 0.5) * self.seg_len_s)) * self.scale
        tk = np.empty((len(x), self.n))
        tk[:, 0] = 1.0
        if self.n > 1:
            tk[:, 1] = x
        x2 = 2.0 * x
        for k in range(2, self.n):
            np.multiply(x2, tk[:, k - 1], out=tk[:, k])
            tk[:, k] -= tk[:, k - 2]
        r = np.einsum("nij,nj->ni", self.coef[i], tk)
        if not with_velocity:
            return r, None
        v = np.einsum("nij,nj->ni", self.dcoef[i], tk[:, : self.n - 1])
        return r, v


class OnboardEphemeris:
    """The onboard Chebyshev ephemeris product (see module docstring).

    Attributes
    ----------
    bodies : tuple of str
        Bodies in `ephemeris.planets.GRAVITY_BODIES` order (rows of `positions_into`).
    gm_m3s2 : ndarray (n_bodies,)
        GM of each body (m^3/s^2), aligned with `bodies`.
    start_s, end_s : float
        Window in TDB seconds since J2000 (inclusive).
    emrat : float
        DE421 Earth/Moon mass ratio used to split the Earth-Moon barycentre.
    path : Path
        The product file.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        arrays = _read_arrays(self.path)
        bodies = tuple(str(b) for b in arrays["bodies"])
        if bodies != GRAVITY_BODIES:
            raise _file_error(self.path, f"bodies {bodies} differ from GRAVITY_BODIES "
                                         f"{GRAVITY_BODIES}")
        series = tuple(str(s) for s in arrays["series"])
        if series != _SERIES:
            raise _file_error(self.path, f"series {series}, expected {_SERIES}")
        self.bodies = bodies
        self.gm_m3s2 = np.array(arrays["gm_m3s2"], dtype=np.float64)
        self.start_s, self.end_s = (float(v) for v in arrays["window_s"])
        self.emrat = float(arrays["emrat"])
        origin = float(arrays["grid_origin_s"])
        self._series = []
        for name, seg_len in zip(series, arrays["seg_len_s"]):
            coef = arrays[f"coef_{name}"]
            if coef.ndim != 3 or coef.shape[1] != 3 or coef.shape[2] < 2:
                raise _file_error(self.path, f"coef_{name} has shape {coef.shape}, "
                                             "expected (segments, 3, degree+1)")
            if not (origin <= self.start_s and origin + coef.shape[0] * seg_len >= self.end_s):
                raise _file_error(self.path, f"coef_{name} does not cover the window")
            if not np.all(np.isfinite(coef)):
                raise _file_error(self.path, f"coef_{name} holds non-finite values")
            self._series.append(_Series(name, origin, seg_len, coef))
        self.series = series
        self.segment_layout = {s.name: (s.seg_len_s, s.n - 1) for s in self._series}
        # Earth = EMB - f_earth * Moon_geo ; Moon = EMB + f_moon * Moon_geo
        self._f_earth = 1.0 / (1.0 + self.emrat)
        self._f_moon = self.emrat / (1.0 + self.emrat)
        self._index = {b: i for i, b in enumerate(bodies)}
        self._s = {s.name: s for s in self._series}
        self._planet_series = tuple((self._index[b], self._s[b]) for b in bodies
                                    if b not in ("earth", "moon"))
        self._i_earth = self._index["earth"]
        self._i_moon = self._index["moon"]
        self._out_shape = (len(bodies), 3)

    @classmethod
    def load(cls, path: str | Path) -> "OnboardEphemeris":
        return cls(path)

    @classmethod
    def load_default(cls) -> "OnboardEphemeris":
        """The committed product for 2026-01-01 .. 2032-01-01 TDB."""
        return cls(DEFAULT_PATH)

    def __repr__(self):
        return (f"OnboardEphemeris({self.path.name}, {len(self.bodies)} bodies, "
                f"{self.start_s:.0f}..{self.end_s:.0f} s TDB)")

    # ---- checked, vectorised convenience ------------------------------------------------------
    def _range_error(self, t_min, t_max):
        return TimeRangeError(
            f"epoch(s) {t_min:.6g}..{t_max:.6g} s TDB since J2000 outside the onboard ephemeris "
            f"window {self.start_s:.0f}..{self.end_s:.0f} s (2026-01-01..2032-01-01 TDB) of "
            f"{self.path.name}")

    def _body_posvel_scalar(self, body, t):
        if body in ("earth", "moon", "emb"):
            ex, ey, ez, evx, evy, evz = self._s["emb"].posvel(t)
            if body == "emb":
                return (ex, ey, ez), (evx, evy, evz)
            mx, my, mz, mvx, mvy, mvz = self._s["moon_geo"].posvel(t)
            f = -self._f_earth if body == "earth" else self._f_moon
            return ((ex + f * mx, ey + f * my, ez + f * mz),
                    (evx + f * mvx, evy + f * mvy, evz + f * mvz))
        x, y, z, vx, vy, vz = self._s[body].posvel(t)
        return (x, y, z), (vx, vy, vz)

    def posvel(self, body: str, t):
        """Position (m) and velocity (m/s) of `body` relative to the SSB (ICRF) at TDB epoch(s) `t`.

        Parameters
        ----------
        body : str
            One of `bodies` (or "emb", the Earth-Moon barycentre).
        t : MissionTime or float or array_like
            TDB epoch(s); floats are seconds since J2000 TDB.

        Returns
        -------
        r_m, v_mps : ndarray, shape t.shape + (3,)

        Raises
        ------
        ValueError
            Unknown body.
        TimeRangeError
            An epoch outside [start_s, end_s] or not finite.
        """
        if body not in self._index and body != "emb":
            raise ValueError(f"unknown body {body!r}; known: {', '.join(self.bodies)}, emb")
        if isinstance(t, (float, int)):
            ts = float(t)
            if not (self.start_s <= ts <= self.end_s):
                raise self._range_error(ts, ts)
            r, v = self._body_posvel_scalar(body, ts)
            return np.array(r), np.array(v)
        ts = t.to_seconds() if isinstance(t, MissionTime) else np.asarray(t, dtype=np.float64)
        shape = ts.shape
        flat = ts.ravel()
        ok = (flat >= self.start_s) & (flat <= self.end_s)
        if not np.all(ok):
            bad = flat[~ok]
            raise self._range_error(float(np.min(bad)), float(np.max(bad)))
        r = np.empty((flat.size, 3))
        v = np.empty((flat.size, 3))
        for lo in range(0, flat.size, _VECTOR_CHUNK):
            sl = slice(lo, lo + _VECTOR_CHUNK)
            r[sl], v[sl] = self._body_posvel_vec(body, flat[sl])
        return r.reshape(shape + (3,)), v.reshape(shape + (3,))

    def _body_posvel_vec(self, body, ts):
        if body in ("earth", "moon", "emb"):
            re, ve = self._s["emb"].posvel_vec(ts)
            if body == "emb":
                return re, ve
            rm, vm = self._s["moon_geo"].posvel_vec(ts)
            f = -self._f_earth if body == "earth" else self._f_moon
            return re + f * rm, ve + f * vm
        return self._s[body].posvel_vec(ts)

    def position(self, body: str, t):
        """Position (m) of `body` relative to the SSB; see `posvel`."""
        return self.posvel(body, t)[0]

    # ---- flight calls: no exceptions, no array allocation ---------------------------------------
    def positions_into(self, t_s: float, out: np.ndarray) -> int:
        """Write SSB positions (m) of all `bodies` at TDB `t_s` into `out` (n_bodies, 3).

        Returns STATUS_OK; STATUS_OUTSIDE_WINDOW when `t_s` is outside [start_s, end_s] or not
        finite; STATUS_BAD_OUTPUT when `out` is not an array of shape (n_bodies, 3). On a nonzero
        status `out` is left untouched.
        """
        t_s = float(t_s)
        if not (self.start_s <= t_s <= self.end_s):
            return STATUS_OUTSIDE_WINDOW
        if getattr(out, "shape", None) != self._out_shape:
            return STATUS_BAD_OUTPUT
        for row, series in self._planet_series:
            x, y, z = series.pos(t_s)
            out[row, 0] = x
            out[row, 1] = y
            out[row, 2] = z
        ex, ey, ez = self._s["emb"].pos(t_s)
        mx, my, mz = self._s["moon_geo"].pos(t_s)
        fe = self._f_earth
        fm = self._f_moon
        i = self._i_earth
        out[i, 0] = ex - fe * mx
        out[i, 1] = ey - fe * my
        out[i, 2] = ez - fe * mz
        i = self._i_moon
        out[i, 0] = ex + fm * mx
        out[i, 1] = ey + fm * my
        out[i, 2] = ez + fm * mz
        return STATUS_OK

    def posvel_into(self, t_s: float, r_out: np.ndarray, v_out: np.ndarray) -> int:
        """Write SSB positions (m) and velocities (m/s) of all `bodies` at TDB `t_s`.

        `r_out` and `v_out` are (n_bodies, 3). Statuses as `positions_into`; on a nonzero status
        both arrays are left untouched.
        """
        t_s = float(t_s)
        if not (self.start_s <= t_s <= self.end_s):
            return STATUS_OUTSIDE_WINDOW
        if (getattr(r_out, "shape", None) != self._out_shape
                or getattr(v_out, "shape", None) != self._out_shape):
            return STATUS_BAD_OUTPUT
        for row, series in self._planet_series:
            x, y, z, vx, vy, vz = series.posvel(t_s)
            r_out[row, 0] = x
            r_out[row, 1] = y
            r_out[row, 2] = z
            v_out[row, 0] = vx
            v_out[row, 1] = vy
            v_out[row, 2] = vz
        ex, ey, ez, evx, evy, evz = self._s["emb"].posvel(t_s)
        mx, my, mz, mvx, mvy, mvz = self._s["moon_geo"].posvel(t_s)
        for i, f in ((self._i_earth, -self._f_earth), (self._i_moon, self._f_moon)):
            r_out[i, 0] = ex + f * mx
            r_out[i, 1] = ey + f * my
            r_out[i, 2] = ez + f * mz
            v_out[i, 0] = evx + f * mvx
            v_out[i, 1] = evy + f * mvy
            v_out[i, 2] = evz + f * mvz
        return STATUS_OK

    def node_evaluator(self, max_nodes: int) -> "NodeEvaluator":
        """A preallocated evaluator of all bodies' positions at up to `max_nodes` epochs at once
        (the nodes of a propagator segment)."""
        return NodeEvaluator(self, max_nodes)


_default = None


def default_onboard() -> OnboardEphemeris:
    """A shared `OnboardEphemeris.load_default()` (loaded once per process)."""
    global _default
    if _default is None:
        _default = OnboardEphemeris.load_default()
    return _default
