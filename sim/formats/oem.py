"""CCSDS Orbit Ephemeris Message (OEM 2.0, KVN) of the navigator's estimated trajectory.

Written and read with the `oem` package (PyPI `oem`, CCSDS 502.0-B-3 KVN/XML): one segment,
CENTER_NAME SOLAR SYSTEM BARYCENTER, REF_FRAME ICRF, TIME_SYSTEM TDB, states in km and km/s,
and a COVARIANCE block per record (the 6x6 position/velocity part of P, km^2, km^2/s, km^2/s^2).
OEM epochs are ISO strings with microseconds (the `oem` package's precision): the state written
is the record's own, at its epoch rounded to 1 us (for 30 km/s: 1.5 cm). A trajectory with
impulsive burns (a run's truth) is written and read as several segments, one per coast arc
(`write_oem_segments`, `read_oem_segments`).

`sim.truth.oem_trajectory.load_oem_trajectory(path)` flies such a file as the truth (a `Trajectory`
(`state(t_s)`, `tdb_minus_tau_s(t_s)`, `t_start_s`, `t_end_s`, float TDB seconds since J2000):
positions by the file's interpolation (INTERPOLATION/INTERPOLATION_DEGREE, as the `oem` package
does: Lagrange or Hermite, default Lagrange 5 -- here done on our side with the same rule on the
SSB states), and the proper-time offset integrated from the Einstein rate along it (DE421).
`utc_iso(records)` gives one UTC ISO string per record (ERFA, `sim.formats.iso_epochs`).
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

import erfa
import numpy as np

from ephemeris.constants import BODY_RADII_KM, GM_M3S2
from ephemeris.errors import InputFileMissing
from ephemeris.planets import default_de421
from ephemeris.timescales import MissionTime, TimeRangeError, mission_to_utc_iso
from sim.formats import FormatError
from sim.formats.deferred_writes import deferrable
from sim.formats.iso_epochs import tdb_isot, utc_isot

CENTER = "SOLAR SYSTEM BARYCENTER"
FRAME = "ICRF"
CENTERS = (CENTER, "SUN")
FRAMES = (FRAME, "EME2000")
TIME_SYSTEM = "TDB"
KM = 1e3
MAX_OEM_BYTES = 256 * 1024**2
# above the Sun's escape speed at its surface (618 km/s): nothing in the solar system is faster
MAX_SPEED_MPS = 1.0e6
# no craft's ephemeris reaches 1000 AU (Voyager 1: ~165 AU in 2025); further is a unit slip
MAX_RADIUS_M = 1000.0 * 149_597_870_700.0
# thrust a single segment may carry: electric propulsion is 1e-5..1e-3 m/s^2; an impulsive
# manoeuvre starts a new segment (CCSDS 502.0-B-3: interpolation does not cross one)
MAX_THRUST_MPS2 = 1e-3
# Lagrange degree written; a segment of fewer states (an arc between close burns) gets n - 1
INTERPOLATION_DEGREE = 5


def _record_times(records) -> MissionTime:
    return MissionTime(np.asarray(records["t_sec"]), np.asarray(records["t_frac"]))


def utc_iso(records, precision: int = 3) -> list[str]:
    """UTC ISO-8601 string of each record's TDB epoch (for a timeline column)."""
    text = utc_isot(_record_times(records), precision)
    return [text] if isinstance(text, str) else text


@deferrable
def write_oem(path, records, object_name="XNAV CRAFT", object_id="XNAV-0",
              originator="xnav", creation_date=None) -> None:
    """Write navigator records (NAV_SOLUTION_DTYPE) as a KVN OEM with covariance blocks."""
    rec = np.asarray(records)
    write_oem_states(path, _record_times(rec), rec["x"][:, :6], rec["P"][:, :6, :6],
                     object_name=object_name, object_id=object_id, originator=originator,
                     creation_date=creation_date)


def write_oem_states(path, times: MissionTime, states, covariances=None,
                     object_name="XNAV CRAFT", object_id="XNAV-0", originator="xnav",
                     creation_date=None) -> None:
    """Write SSB/ICRF/TDB states (N, 6; m, m/s) and optional covariances (N, 6, 6; SI) as KVN.

    The text is formatted here, with numpy, in the layout the `oem` package writes (floats
    `%.14e`, epochs to 1 us): the package builds it by repeated string concatenation, 4 s for
    the default run's 9676 states and covariances (quadratic in the row count), against 0.3 s
    here. `tests/test_formats_io.py` checks the two byte for byte and reads ours back with the
    package."""
    created = creation_date or _now_utc_iso()
    Path(path).write_text(_header(created, originator)
                          + _segment_text(times, states, covariances, object_name, object_id))


def write_oem_segments(path, segments, object_name="XNAV CRAFT", object_id="XNAV-0",
                       originator="xnav", creation_date=None) -> None:
    """Write several data segments [(times MissionTime, states (N, 6) m and m/s), ...] of one
    object, each as `write_oem_states` writes its one (no covariance): a trajectory with
    impulsive manoeuvres, one segment per coast arc (CCSDS 502.0-B-3: interpolation does not
    cross a segment boundary), the arc after a burn starting at the epoch where the one before
    ends."""
    created = creation_date or _now_utc_iso()
    Path(path).write_text(_header(created, originator) + "".join(
        _segment_text(t, xv, None, object_name, object_id) for t, xv in segments))


def _header(created: str, originator: str) -> str:
    return "\n".join(["CCSDS_OEM_VERS = 2.0", f"CREATION_DATE = {created}",
                      f"ORIGINATOR = {originator}", ""]) + "\n"


def _segment_text(times: MissionTime, states, covariances, object_name, object_id) -> str:
    """One segment (metadata, states, optional covariance block) in KVN."""
    xv = np.asarray(states, np.float64)
    if len(xv) < 2:
        raise ValueError("write_oem: need at least 2 records for an ephemeris")
    if np.any(np.diff(times - times[0]) <= 0):
        raise ValueError("write_oem: record epochs must increase strictly")
    iso = tdb_isot(times, 6)               # astropy's `.isot` text, without astropy
    head = ["META_START", f"OBJECT_NAME = {object_name}", f"OBJECT_ID = {object_id}",
            f"CENTER_NAME = {CENTER}", f"REF_FRAME = {FRAME}", f"TIME_SYSTEM = {TIME_SYSTEM}",
            f"START_TIME = {iso[0]}", f"STOP_TIME = {iso[-1]}", "INTERPOLATION = LAGRANGE",
            f"INTERPOLATION_DEGREE = {min(INTERPOLATION_DEGREE, len(xv) - 1)}", "META_STOP", ""]
    parts = ["\n".join(head) + "\n",
             _kvn_rows(iso, xv / KM, "{} " + " ".join(["{:.14e}"] * 6)), "\n"]
    if covariances is not None:
        p = np.asarray(covariances, np.float64) / KM**2
        rows, cols = np.tril_indices(6)
        lower = p[:, rows, cols]                  # row-major lower triangle, as KVN lists it
        # EPOCH line, then lower-triangle rows of 1..6 entries
        layout = "\n".join(["EPOCH = {}"] + [" ".join(["{:.14e}"] * n) for n in range(1, 7)])
        parts += ["COVARIANCE_START\n", _kvn_rows(iso, lower, layout), "COVARIANCE_STOP\n\n"]
    return "".join(parts)


def _kvn_rows(iso, values, layout: str) -> str:
    """One `layout`-formatted block per epoch (epoch string first, then the row's values).

    Formatted with `%` (the layout's "{}" as "%s", "{:.14e}" as "%.14e"): the same text as
    str.format (one float formatter, also for nan, inf and -0), a quarter faster."""
    pct = layout.replace("%", "%%").replace("{:.14e}", "%.14e").replace("{}", "%s")
    return "".join([pct % (e, *row) + "\n" for e, row in zip(iso, values.tolist())])


def _now_utc_iso() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")


def read_oem(path, check_dynamics: bool = True):
    """(times MissionTime TDB, states (N, 6) m and m/s, covariances (N, 6, 6) SI or None).

    An OEM is an ephemeris: one trajectory. With `check_dynamics` (the default) the states must
    be one a craft can fly (`check_trajectory`: outside every body, velocities that agree with
    the positions' differences); False reads states that are not a trajectory (a frame test's
    random states).

    CENTER_NAME SOLAR SYSTEM BARYCENTER or SUN (moved to the SSB with DE421), REF_FRAME ICRF or
    EME2000 (rotated to ICRF by the IAU 2000 frame bias, ERFA `bp00`: up to 23 mas, 17 km at
    1 AU), TIME_SYSTEM TDB and one segment (several: `read_oem_segments`); anything else is
    refused by keyword. The states are checked for what a file in the wrong units or with
    made-up numbers breaks (`check_states`)."""
    segs = _open_segments(path)
    if len(segs) != 1:
        raise FormatError(f"{path}: {len(segs)} segments; one SSB segment supported here (a "
                          "trajectory with manoeuvres, one segment per arc, flies as a truth)")
    return _segment_states(path, segs[0], check_dynamics)


def read_oem_segments(path, check_dynamics: bool = True) -> list:
    """[(times, states, covariances), ...] of every data segment, in file order, each read and
    checked as `read_oem` reads its one."""
    return [_segment_states(path, seg, check_dynamics) for seg in _open_segments(path)]


def _open_segments(path) -> list:
    path = Path(path)
    if path.exists() and not path.is_file():
        raise FormatError(f"OEM file {path}: not a regular file (a directory, FIFO or device)")
    if not path.is_file():
        raise InputFileMissing(f"OEM file not found: {path}")
    if path.stat().st_size > MAX_OEM_BYTES:
        raise FormatError(f"OEM file {path}: {path.stat().st_size} bytes, above the limit "
                          f"{MAX_OEM_BYTES} bytes")
    # lazy: the `oem` package costs ~0.1 s at import; writing (every run) never needs it
    from oem import OrbitEphemerisMessage

    try:
        msg = OrbitEphemerisMessage.open(str(path))
    except Exception as exc:
        raise FormatError(f"{path}: not a readable CCSDS OEM ({exc})") from None
    return list(msg.segments)


def _segment_states(path, seg, check_dynamics: bool):
    md = seg.metadata
    for key, allowed in (("CENTER_NAME", CENTERS), ("REF_FRAME", FRAMES),
                         ("TIME_SYSTEM", ("TDB",))):
        if str(md[key]).upper() not in allowed:
            raise FormatError(f"{path}: {key} = {md[key]} not supported "
                              f"(supported: {', '.join(allowed)})")
    try:
        return _states_of(path, seg, md, check_dynamics)
    except TimeRangeError as exc:           # DE421 (SUN centre, the bodies' positions)
        raise FormatError(f"{path}: {exc}") from None


def _states_of(path, seg, md, check_dynamics: bool):
    states = list(seg.states)
    times = _times_from_astropy([s.epoch for s in states])
    xv = np.array([np.concatenate([s.position, s.velocity]) for s in states]) * KM
    covs = list(seg.covariances)
    cov = np.array([c.matrix for c in covs]) * KM**2 if covs else None
    if str(md["REF_FRAME"]).upper() == "EME2000":
        rot = np.kron(np.eye(2), _frame_bias().T)          # EME2000 -> ICRF on r and v
        xv = xv @ rot.T
        cov = None if cov is None else rot @ cov @ rot.T
    if str(md["CENTER_NAME"]).upper() == "SUN":
        r_sun, v_sun = default_de421().posvel("sun", times.to_seconds())
        xv = xv + np.concatenate([r_sun, v_sun], axis=-1)
    if check_dynamics:
        check_trajectory(path, times, xv)
    else:
        _check_records(path, times, xv)
    return times, xv, cov


def _check_records(path, times: MissionTime, xv) -> None:
    """Every state finite, epochs strictly increasing, no speed above `MAX_SPEED_MPS`."""
    xv = np.asarray(xv, np.float64)
    if len(xv) < 2:
        raise FormatError(f"{path}: {len(xv)} state(s); an ephemeris needs at least 2")
    bad = ~np.all(np.isfinite(xv), axis=1)
    if np.any(bad):
        raise FormatError(f"{path}: state {int(np.argmax(bad))} is not finite")
    dt = np.diff(times - times[0])
    if np.any(dt <= 0):
        raise FormatError(f"{path}: state {int(np.argmax(dt <= 0)) + 1}: epochs must increase "
                          "strictly")
    radius = np.linalg.norm(xv[:, :3], axis=1)
    if np.any(radius > MAX_RADIUS_M):
        k = int(np.argmax(radius))
        raise FormatError(f"{path}: state {k}: {radius[k] / KM:.6g} km from the SSB, beyond "
                          "1000 AU (positions in m labelled km?)")
    speed = np.linalg.norm(xv[:, 3:], axis=1)
    if np.any(speed > MAX_SPEED_MPS):
        k = int(np.argmax(speed))
        raise FormatError(f"{path}: state {k}: speed {speed[k] / KM:.6g} km/s, above "
                          f"{MAX_SPEED_MPS / KM:g} km/s (the Sun's escape speed at its surface "
                          "is 618 km/s; velocities in m/s labelled km/s?)")


def check_trajectory(path, times: MissionTime, xv) -> None:
    """Refuse, for a file read as a trajectory, states no craft can have: those `_check_records`
    refuses, a position inside the Sun or a planet, or velocities that disagree with the
    positions' differences.

    The last is kinematics: over a step dt, (r1 - r0) / dt is the mean velocity, and the
    trapezoid rule gives |(r1 - r0) / dt - (v0 + v1) / 2| <= dt^2 / 12 max|da/dt| for a smooth
    acceleration a. Gravity's jerk from a body at distance d, relative velocity u is at most
    2 GM |u| / d^3 (d/dt of GM d_vec / d^3), taken at the larger of the step's ends and doubled
    (the step is short against the encounter time d / u: coarser sampling cannot be
    interpolated anyway; a step longer than the Sun's d / u is refused). Thrust inside one segment (at most MAX_THRUST_MPS2, switching on or
    off anywhere in the step) adds at most MAX_THRUST_MPS2 dt. Tolerance twice the sum, plus
    the file's 14-digit rounding of the positions. A velocity scaled or replaced, velocities in
    m/s labelled km/s, positions in the wrong unit, or states made up miss it by orders of
    magnitude. The velocity change over a step is held to gravity's the same way (trapezoid
    error at most jerk dt^2 / 4). A single step that fails while every other agrees with
    gravity, and whose two states an impulsive burn somewhere in the step joins, is refused as
    what it is: a manoeuvre inside the segment, with its dv and epoch."""
    xv = np.asarray(xv, np.float64)
    _check_records(path, times, xv)
    dt = np.diff(times - times[0])
    r, v = xv[:, :3], xv[:, 3:]
    eph = default_de421()
    t_s = times.to_seconds()
    jerk = np.zeros(len(r))
    for body, radius_km in BODY_RADII_KM.items():
        r_b, v_b = eph.posvel(body, t_s)
        d = np.linalg.norm(r - r_b, axis=1)
        if body == "sun":
            reach = np.minimum(d[1:], d[:-1]) / np.maximum(np.linalg.norm(v - v_b, axis=1)[1:],
                                                           1.0)
            if np.any(dt > reach):
                k = int(np.argmax(dt / reach))
                raise FormatError(f"{path}: states {k}-{k + 1}: {dt[k]:g} s apart, longer than "
                                  f"the {reach[k]:.4g} s in which the craft moves by its "
                                  "distance from the Sun: no interpolation crosses such a step")
        inside = d < radius_km * KM
        if np.any(inside):
            k = int(np.argmax(inside))
            raise FormatError(f"{path}: state {k} is inside the {body} ({d[k] / KM:.0f} km from "
                              f"its centre, radius {radius_km:g} km)")
        jerk += 2.0 * GM_M3S2[body] * np.linalg.norm(v - v_b, axis=1) / d**3
    accel = point_mass_gravity(t_s, r)
    v_from_r = np.diff(r, axis=0) / dt[:, None]
    mismatch = np.linalg.norm(v_from_r - 0.5 * (v[1:] + v[:-1]), axis=1)
    j_step = 2.0 * np.maximum(jerk[1:], jerk[:-1])
    rounding = 2e-13 * np.linalg.norm(r[1:], axis=1) / dt
    tol = 2.0 * (j_step * dt**2 / 12.0 + MAX_THRUST_MPS2 * dt) + rounding
    # the velocity change against gravity's: the trapezoid rule on a (|a'| <= jerk) errs by at
    # most jerk dt^2 / 4; thrust adds MAX_THRUST_MPS2 dt. An impulsive burn inside the segment
    # breaks this one first (10 m/s in an hour's step passes the positions' test, 1.6 m/s off)
    dv_gravity = 0.5 * (accel[1:] + accel[:-1]) * dt[:, None]
    dv_off = np.linalg.norm(np.diff(v, axis=0) - dv_gravity, axis=1)
    tol_dv = 2.0 * (j_step * dt**2 / 4.0 + MAX_THRUST_MPS2 * dt) + \
        2e-13 * np.linalg.norm(v[1:], axis=1)
    bad = (mismatch > tol) | (dv_off > tol_dv)
    if not np.any(bad):
        return
    k = int(np.argmax(np.maximum(mismatch / tol, dv_off / tol_dv)))
    burn = _impulse_in_step(r, v, accel, dt, k, tol[k])
    if burn is not None and np.count_nonzero(bad) == 1:
        tau, dv = burn
        raise FormatError(
            f"{path}: states {k}-{k + 1}: a manoeuvre inside the segment: the states before and "
            f"after agree with gravity, and these two with an impulsive burn of "
            f"{np.linalg.norm(dv):.4g} m/s about {tau:.0f} s after state {k} (UTC "
            f"{mission_to_utc_iso(times[k] + tau)}); an impulsive manoeuvre ends a "
            "segment (CCSDS 502.0-B-3: interpolation does not cross it): write one segment "
            "per coast arc, split at the burn")
    if mismatch[k] > tol[k]:
        raise FormatError(f"{path}: states {k}-{k + 1}: the velocities differ from the "
                          f"positions' difference by {mismatch[k] / KM:.6g} km/s over "
                          f"{dt[k]:g} s (at most {tol[k] / KM:.3g} km/s under gravity and "
                          f"{MAX_THRUST_MPS2:g} m/s^2 of thrust): velocity or position in the "
                          "wrong unit, or not one trajectory")
    raise FormatError(f"{path}: states {k}-{k + 1}: the velocity changes by {dv_off[k]:.4g} m/s "
                      f"more than gravity's over {dt[k]:g} s (at most {tol_dv[k]:.3g} m/s with "
                      f"{MAX_THRUST_MPS2:g} m/s^2 of thrust): not one trajectory")


def _impulse_in_step(r, v, accel, dt, k: int, tol_v: float):
    """(tau s, dv m/s) of an impulsive burn at k + tau that joins states k and k + 1 (each
    moving under the mean gravity a of the step: r1 - r0 = v0 tau + a tau^2 / 2 + v1 (dt - tau)
    - a (dt - tau)^2 / 2), or None when no tau in [0, dt] fits the positions to tol_v dt."""
    h = float(dt[k])
    a = 0.5 * (accel[k] + accel[k + 1])
    tau = np.linspace(0.0, h, 4001)[:, None]
    rest = h - tau
    pred = v[k] * tau + 0.5 * a * tau**2 + v[k + 1] * rest - 0.5 * a * rest**2
    miss = np.linalg.norm(pred - (r[k + 1] - r[k]), axis=1)
    i = int(np.argmin(miss))
    if miss[i] > tol_v * h:
        return None
    return float(tau[i, 0]), v[k + 1] - v[k] - a * h


# a coast's non-gravitational acceleration: solar radiation pressure on 0.17 m^2/kg at 1 AU
# (a craft's area-to-mass is 0.005..0.05 m^2/kg), beside the point-mass gravity of DE421's bodies
MAX_COAST_ACCEL_MPS2 = 1e-6


def point_mass_gravity(t_s, r) -> np.ndarray:
    """Acceleration (N, 3) m/s^2 of DE421's bodies (`BODY_RADII_KM`) as point masses at r."""
    eph = default_de421()
    accel = np.zeros_like(r)
    for body in BODY_RADII_KM:
        r_b, _ = eph.posvel(body, t_s)
        d = np.linalg.norm(r - r_b, axis=1)
        accel -= GM_M3S2[body] * (r - r_b) / d[:, None] ** 3
    return accel


def coast_residuals(times: MissionTime, xv):
    """Per step k -> k+1: (position residual m, velocity residual m/s, their tolerances) of the
    states against a coast under point-mass gravity.

    Position: r1 - r0 = dt (v0 + v1) / 2 + dt^2 (a0 - a1) / 12 + O(dt^5) (the Euler-Maclaurin
    formula: the two-point Hermite quadrature of v, exact for a quintic), so a trajectory's
    positions and velocities agree to metres' fractions while a state that jumps (an estimate
    updated at a measurement) misses by the jump. Velocity: v1 - v0 against the trapezoid of
    gravity. Tolerances: a non-gravitational acceleration up to MAX_COAST_ACCEL_MPS2 varying
    within the step (A dt^2 / 8 on the position, A dt on the velocity), and the file's 14-digit
    rounding."""
    xv = np.asarray(xv, np.float64)
    r, v = xv[:, :3], xv[:, 3:]
    dt = np.diff(times - times[0])[:, None]
    a = point_mass_gravity(times.to_seconds(), r)
    dr = np.linalg.norm(np.diff(r, axis=0) - dt * 0.5 * (v[1:] + v[:-1])
                        - dt**2 * (a[:-1] - a[1:]) / 12.0, axis=1)
    dv = np.linalg.norm(np.diff(v, axis=0) - dt * 0.5 * (a[1:] + a[:-1]), axis=1)
    dt = dt[:, 0]
    tol_r = MAX_COAST_ACCEL_MPS2 * dt**2 / 8.0 + 2e-13 * np.linalg.norm(r[1:], axis=1) \
        + 2e-13 * np.linalg.norm(v[1:], axis=1) * dt
    tol_v = MAX_COAST_ACCEL_MPS2 * dt + 2e-13 * np.linalg.norm(v[1:], axis=1)
    return dr, dv, tol_r, tol_v


def coast_warning(path, times: MissionTime, xv) -> str | None:
    """None when the states are one coast (`coast_residuals`), else a line that says how far
    they are from one: the largest position and velocity jumps and how many steps jump. A
    filter's estimate (`xnav run`'s trajectory.oem) is such a file: flown as the truth, its
    jumps are the truth's, and the run's errors and NEES are against them."""
    dr, dv, tol_r, tol_v = coast_residuals(times, xv)
    bad = (dr > tol_r) | (dv > tol_v)
    if not np.any(bad):
        return None
    k = int(np.argmax(np.maximum(dr / tol_r, dv / tol_v)))
    return (f"OEM {path}: not one coast under gravity: {int(bad.sum())} of {len(dr)} steps "
            f"jump beyond a {MAX_COAST_ACCEL_MPS2:g} m/s^2 non-gravitational acceleration, "
            f"the largest {float(dr.max()):.4g} m in position and {float(dv.max()):.4g} m/s in "
            f"velocity (states {k}-{k + 1}: {dr[k]:.4g} m, {dv[k]:.4g} m/s; at most "
            f"{tol_r[k]:.3g} m, {tol_v[k]:.3g} m/s): a filter's estimate (updated at each "
            "measurement) or a thrust arc, not a coast; flown as given")


def _frame_bias() -> np.ndarray:
    """IAU 2000 frame-bias matrix B (v_EME2000 = B v_ICRF), ERFA bp00 (constant)."""
    rb, _rp, _rbp = erfa.bp00(2451545.0, 0.0)
    return np.asarray(rb)


def _times_from_astropy(epochs) -> MissionTime:
    from ephemeris.offline import configure_astropy

    configure_astropy()
    # lazy: astropy.time costs ~0.3 s at import; only reading an OEM needs it
    from astropy.time import Time

    t = Time(epochs).tdb
    return MissionTime.from_jd(t.jd1, t.jd2)


__all__ = ["write_oem", "write_oem_segments", "read_oem", "read_oem_segments", "check_trajectory", "coast_warning", "utc_iso"]
