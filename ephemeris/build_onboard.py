"""Ground-side builder of the onboard ephemeris product (Chebyshev tables fitted to DE421).

The product covers the mission window 2026-01-01 .. 2032-01-01 TDB. Each stored series is a chain
of equal-length segments, each an independent Chebyshev expansion of the three ICRF position
components (m) in the segment's normalised time; velocities come from the derivative of that
series. Stored series: the Sun, the planets' system barycentres, the Earth-Moon barycentre (EMB)
and the geocentric Moon. Earth and Moon follow from EMB and the geocentric Moon with DE421's
Earth/Moon mass ratio (EMRAT, read off the kernel), exactly as DE421 itself relates them, so the
hard lunar motion is fitted once instead of twice.

Segment grids start at a DE421 record boundary (JD 2461040.5, one day before the window) so that
a segment never straddles a DE421 record junction, where DE421's higher derivatives jump.
Segment lengths and degrees were chosen by `survey` (run ``python -m ephemeris.build_onboard
--survey``): for each series the layout with the fewest stored numbers whose position and
velocity errors against DE421 stay below `POSITION_TOL_M` and `VELOCITY_TOL_MPS`.

The fit is interpolation at the Chebyshev-Gauss nodes of each segment, with every coefficient
summed by `math.fsum` (correctly rounded), and the file is written with fixed zip metadata, so a
rebuild reproduces the committed file bit for bit. Run ``python -m ephemeris.build_onboard`` to
rebuild `ephemeris/data/onboard_de421_2026_2032.npz`.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
import zipfile
from pathlib import Path

import numpy as np
from jplephem.spk import SPK

from ephemeris.constants import DAY_S, GM_M3S2, JD_J2000
from ephemeris.onboard import content_digest
from ephemeris.planets import GRAVITY_BODIES, de421_path

FORMAT_VERSION = 1
DEFAULT_PATH = Path(__file__).parent / "data" / "onboard_de421_2026_2032.npz"
BUILD_COMMAND = "python -m ephemeris.build_onboard"

WINDOW_START_JD = 2_461_041.5        # 2026-01-01 00:00 TDB
WINDOW_END_JD = 2_463_232.5          # 2032-01-01 00:00 TDB
GRID_ORIGIN_JD = 2_461_040.5         # DE421 record boundary (all its record lengths divide 32 d)

# Selection tolerances for the survey: ten times tighter than the product's 1 m, 1 mm/s budget.
POSITION_TOL_M = 0.1
VELOCITY_TOL_MPS = 1.0e-4

# series name -> (SPK (center, target) pairs added / subtracted from the SSB)
SERIES_SOURCES = {
    "sun": (((0, 10),), ()),
    "mercury": (((0, 1),), ()),
    "venus": (((0, 2),), ()),
    "emb": (((0, 3),), ()),
    "moon_geo": (((3, 301),), ((3, 399),)),   # Moon relative to Earth
    "mars": (((0, 4),), ()),
    "jupiter": (((0, 5),), ()),
    "saturn": (((0, 6),), ()),
    "uranus": (((0, 7),), ()),
    "neptune": (((0, 8),), ()),
    "pluto": (((0, 9),), ()),
}
SERIES = tuple(SERIES_SOURCES)

# series -> (segment length in days, polynomial degree), from `survey` (see module docstring).
LAYOUT = {
    "sun": (32.0, 10),
    "mercury": (8.0, 11),
    "venus": (32.0, 11),
    "emb": (32.0, 13),
    "moon_geo": (8.0, 13),
    "mars": (64.0, 12),
    "jupiter": (64.0, 6),
    "saturn": (64.0, 5),
    "uranus": (64.0, 4),
    "neptune": (64.0, 4),
    "pluto": (64.0, 4),
}

SURVEY_LENGTHS_DAYS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
# Degree at most 13 (14 coefficients, as DE421 uses at most): bounds the per-call cost.
SURVEY_DEGREES = tuple(range(3, 14))


def jd_to_s(jd: float) -> float:
    """TDB Julian date to TDB seconds since J2000 (exact for the half-integer dates used here)."""
    return (jd - JD_J2000) * DAY_S


class _Kernel:
    """DE421 positions (m) of the stored series, sampled at two-part TDB Julian dates."""

    def __init__(self, path=None):
        self.path = Path(path) if path is not None else de421_path()
        self.spk = SPK.open(str(self.path))

    def close(self):
        self.spk.close()

    def position_m(self, series: str, jd1, jd2) -> np.ndarray:
        """Position of `series` at jd1 + jd2, shape (3,) + jd.shape, in metres."""
        plus, minus = SERIES_SOURCES[series]
        r = 0.0
        for pair in plus:
            r = r + self.spk[pair].compute(jd1, jd2)
        for pair in minus:
            r = r - self.spk[pair].compute(jd1, jd2)
        return np.asarray(r) * 1e3

    def posvel(self, series: str, jd1, jd2):
        """Position (m) and velocity (m/s) of `series`, each shape (3,) + jd.shape."""
        plus, minus = SERIES_SOURCES[series]
        r = 0.0
        v = 0.0
        for sign, pairs in ((1.0, plus), (-1.0, minus)):
            for pair in pairs:
                p, d = self.spk[pair].compute_and_differentiate(jd1, jd2)
                r = r + sign * p
                v = v + sign * d
        return np.asarray(r) * 1e3, np.asarray(v) * (1e3 / DAY_S)

    def emrat(self) -> float:
        """DE421's Earth/Moon mass ratio: least-squares ratio of its Moon and Earth coefficients.

        DE421 stores Earth - EMB = -(Moon - EMB) / EMRAT, so the ratio is recovered to rounding.
        """
        moon = self.spk[3, 301].load_array()[2].ravel()
        earth = self.spk[3, 399].load_array()[2].ravel()
        num = math.fsum((-moon * earth).tolist())
        den = math.fsum((earth * earth).tolist())
        return num / den


def segment_count(seg_len_days: float) -> int:
    """Segments from the grid origin needed to cover the whole window."""
    return int(math.ceil((WINDOW_END_JD - GRID_ORIGIN_JD) / seg_len_days))


def _nodes(degree: int):
    """Chebyshev-Gauss nodes x_k and the matrix T_j(x_k) (rows j, columns k), via math.cos."""
    n = degree + 1
    angles = [math.pi * (k + 0.5) / n for k in range(n)]
    x = np.array([math.cos(a) for a in angles])
    tjk = np.array([[math.cos(j * a) for a in angles] for j in range(n)])
    return x, tjk


def fit_segments(kernel: _Kernel, series: str, seg_len_days: float, degree: int,
                 indices, exact: bool = True) -> np.ndarray:
    """Chebyshev coefficients (len(indices), 3, degree+1) of `series` on grid segments `indices`.

    Interpolation at the degree+1 Chebyshev-Gauss nodes of each segment. With `exact` each
    coefficient is a correctly rounded sum (`math.fsum`), so results do not depend on BLAS.
    """
    indices = np.asarray(indices, dtype=np.int64)
    n = degree + 1
    x, tjk = _nodes(degree)
    half_days = 0.5 * seg_len_days
    # jd1 = segment midpoint (exact: a multiple of 0.5 d), jd2 = node offset in days
    jd1 = (GRID_ORIGIN_JD + (indices.astype(np.float64) + 0.5) * seg_len_days)[:, None] + 0.0 * x
    jd2 = np.broadcast_to(x * half_days, jd1.shape)
    r = kernel.position_m(series, jd1.ravel(), np.ascontiguousarray(jd2).ravel())
    r = r.reshape(3, len(indices), n).transpose(1, 0, 2)          # (seg, axis, node)
    if not exact:
        c = (r @ tjk.T) * (2.0 / n)
    else:
        prod = r[:, :, None, :] * tjk[None, None, :, :]           # (seg, axis, j, node)
        flat = prod.reshape(-1, n)
        c = np.array([math.fsum(row) for row in flat.tolist()]).reshape(len(indices), 3, n)
        c *= 2.0 / n
    c[:, :, 0] *= 0.5
    return c


def chebyshev_posvel(coef: np.ndarray, x: np.ndarray, seg_len_s: float):
    """Evaluate coefficient rows `coef` (N, 3, n) at normalised times `x` (N,): r (N,3), v (N,3)."""
    n = coef.shape[-1]
    t = np.empty((len(x), n))
    dt = np.empty((len(x), n))
    t[:, 0] = 1.0
    dt[:, 0] = 0.0
    if n > 1:
        t[:, 1] = x
        dt[:, 1] = 1.0
    for k in range(2, n):
        t[:, k] = 2.0 * x * t[:, k - 1] - t[:, k - 2]
        dt[:, k] = 2.0 * t[:, k - 1] + 2.0 * x * dt[:, k - 1] - dt[:, k - 2]
    r = np.einsum("nij,nj->ni", coef, t)
    v = np.einsum("nij,nj->ni", coef, dt) * (2.0 / seg_len_s)
    return r, v


def layout_errors(kernel: _Kernel, series: str, seg_len_days: float, degree: int,
                  points_per_segment: int = 24, exact: bool = False):
    """Max position (m) and velocity (m/s) error of a layout over the window, against DE421."""
    nseg = segment_count(seg_len_days)
    idx = np.arange(nseg)
    coef = fit_segments(kernel, series, seg_len_days, degree, idx, exact=exact)
    # evaluation points: both ends and interior points of every segment
    x = np.linspace(-1.0, 1.0, points_per_segment)
    seg = np.repeat(idx, len(x))
    xx = np.tile(x, nseg)
    jd1 = GRID_ORIGIN_JD + (seg + 0.5) * seg_len_days
    jd2 = xx * 0.5 * seg_len_days
    inside = (jd1 + jd2 >= WINDOW_START_JD) & (jd1 + jd2 <= WINDOW_END_JD)
    seg, xx, jd1, jd2 = seg[inside], xx[inside], jd1[inside], jd2[inside]
    r_ref, v_ref = kernel.posvel(series, jd1, jd2)
    r, v = chebyshev_posvel(coef[seg], xx, seg_len_days * DAY_S)
    dr = np.max(np.linalg.norm(r - r_ref.T, axis=1))
    dv = np.max(np.linalg.norm(v - v_ref.T, axis=1))
    return float(dr), float(dv)


def survey(kernel: _Kernel, series_names=SERIES, out=sys.stdout) -> dict:
    """For each series, the passing layout with the fewest stored numbers; prints the table.

    Returns {series: (seg_len_days, degree, n_numbers, pos_err_m, vel_err_mps)}.
    """
    best = {}
    for name in series_names:
        candidates = []
        for length in SURVEY_LENGTHS_DAYS:
            for degree in SURVEY_DEGREES:
                dr, dv = layout_errors(kernel, name, length, degree)
                if dr <= POSITION_TOL_M and dv <= VELOCITY_TOL_MPS:
                    size = segment_count(length) * 3 * (degree + 1)
                    candidates.append((size, degree, length, dr, dv))
                    break  # higher degrees at this length only cost more
        if not candidates:
            raise RuntimeError(f"no surveyed layout meets the tolerances for {name}")
        size, degree, length, dr, dv = min(candidates)
        best[name] = (length, degree, size, dr, dv)
        for c in sorted(candidates, key=lambda c: c[2]):
            mark = "*" if c[2] == length else " "
            print(f"{mark} {name:9s} {c[2]:5.0f} d  degree {c[1]:2d}  numbers {c[0]:6d}  "
                  f"pos {c[3]:.2e} m  vel {c[4]:.2e} m/s", file=out)
    return best


def build_arrays(kernel: _Kernel, layout=None) -> dict:
    """All arrays of the product file (name -> ndarray), deterministically."""
    layout = LAYOUT if layout is None else layout
    arrays = {
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "bodies": np.array(GRAVITY_BODIES),
        "gm_m3s2": np.array([GM_M3S2[b] for b in GRAVITY_BODIES], dtype=np.float64),
        "series": np.array(SERIES),
        "window_s": np.array([jd_to_s(WINDOW_START_JD), jd_to_s(WINDOW_END_JD)]),
        "grid_origin_s": np.array(jd_to_s(GRID_ORIGIN_JD)),
        "emrat": np.array(kernel.emrat()),
        "source": np.array(f"DE421 ({kernel.path.name}) via jplephem; {BUILD_COMMAND}"),
    }
    seg_len = []
    for name in SERIES:
        length_days, degree = layout[name]
        seg_len.append(length_days * DAY_S)
        nseg = segment_count(length_days)
        coef = fit_segments(kernel, name, length_days, degree, np.arange(nseg))
        arrays[f"coef_{name}"] = coef
    arrays["seg_len_s"] = np.array(seg_len)
    arrays["digest"] = np.array(content_digest(arrays))
    return arrays


def write_npz(path: Path, arrays: dict) -> None:
    """Write an .npz (readable by numpy.load) with fixed zip metadata, so bytes are reproducible."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for key in sorted(arrays):
            info = zipfile.ZipInfo(key + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(arrays[key]), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    Path(path).write_bytes(buf.getvalue())


def build(path: Path = DEFAULT_PATH, kernel_path=None) -> Path:
    """Build the product from DE421 and write it to `path`."""
    kernel = _Kernel(kernel_path)
    try:
        arrays = build_arrays(kernel)
    finally:
        kernel.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_npz(path, arrays)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog=BUILD_COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_PATH, help="product file to write")
    parser.add_argument("--survey", action="store_true",
                        help="measure candidate layouts against DE421 and print them (no file)")
    args = parser.parse_args(argv)
    if args.survey:
        kernel = _Kernel()
        try:
            best = survey(kernel)
        finally:
            kernel.close()
        print("chosen:", {k: v[:2] for k, v in best.items()})
        return 0
    path = build(args.output)
    print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
