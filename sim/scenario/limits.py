"""Limits on scenario values, and the checks of a whole run against the physical world.

Every limit is stated here once, used by the key declarations (`sim.scenario.key.Key`) and printed
in the error when a value breaks it, so the user reads the key, the value and the limit in one line.
Why these numbers:
- the run must lie inside both ephemerides for its whole length (start - 0, end + margins):
  the onboard product (2026-01-01 .. 2032-01-01 TDB, `ephemeris.onboard`) is the narrower one;
  the truth's DE421 spans 1899-07-29 .. 2053-10-09, so it never binds inside the onboard window;
- a craft cannot start inside the Sun or a planet (IAU 2015 mean/equatorial radii below);
- 1000 km/s is above the Sun's escape speed at its surface (618 km/s), far below c (0.33 % c);
- one impulsive manoeuvre of more than 10 km/s is beyond any chemical stage;
- truth mismatches (`[truth]`, sim.truth.mismatch): a clock-noise factor above 100 (40 dB) or an
  ephemeris offset above 10^4 km is no DE-release or oscillator-datasheet difference but a typo;
  a DM-distance fractional sigma above 2 (a factor e^2 = 7) is beyond any DM-model disagreement;
- sizes are bounded so that a typo (1e9 buffer events, 1e6 days) is an error, not a MemoryError.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ephemeris.constants import AU_M, BODY_RADII_KM, DAY_S, JD_J2000
from ephemeris.errors import InputError
from ephemeris.frames import ecliptic_to_icrf
from ephemeris.planets import default_de421
from ephemeris.pulsars import PULSAR_NAMES  # noqa: F401  (the names a scenario may schedule)
from ephemeris.timescales import MissionTime, utc_to_mission
from sim.scenario.ground_keys import check_ground
from sim.truth.cruise_design import load_design
from sim.truth.spec import truth_margin_s


class ScenarioError(InputError):
    """A scenario file that cannot be run: says which file, which key and why."""


# Onboard ephemeris product window, JD TDB (see ephemeris/build_onboard.py).
ONBOARD_START_JD, ONBOARD_END_JD = 2_461_041.5, 2_463_232.5
DE421_START_JD, DE421_END_JD = 2_414_864.5, 2_471_184.5

MAX_DAYS = 2191.0                 # the onboard window: 6 years
MAX_SEED = 2**32 - 1
MAX_CYCLES = 1_000_000            # navigator cycles in one run
MAX_UPLOADS = 100_000             # timing-model uploads in one run
MAX_BUFFER_EVENTS = 10_000_000    # one dwell's event buffer (16 B each: 160 MB)
MAX_TEMPLATE_COUNTS = 100_000_000  # ground photons folded for a template (drawn: 8 B each)
MAX_SPEED_KMS = 1000.0
MAX_DV_MPS = 10_000.0
MAX_DISTANCE_AU = 1000.0
MIN_STEP_S = 1.0
MAX_CYCLE_S = DAY_S
MIN_INTERVAL_DAYS = 0.01          # uploads at most every 14.4 min
MAX_CLOCK_NOISE_FACTOR = 100.0    # truth clock noise / the filter's, at most
MAX_EPHEMERIS_ERROR_KM = 1.0e4    # truth minus DE421 offset amplitude per body
MAX_DM_DISTANCE_FRAC_SIGMA = 2.0  # log-normal sigma of a DM distance

# body radii (IAU 2015 nominal): ephemeris.constants.BODY_RADII_KM, shared with the truth


def _onboard_window_s():
    return ((ONBOARD_START_JD - JD_J2000) * DAY_S, (ONBOARD_END_JD - JD_J2000) * DAY_S)


def run_start_s(s: dict, source: str):
    """Start epoch (TDB s since J2000) of a run, or None when unknown (no cruise design cached)."""
    if s["trajectory"].kind == "cruise_to_mars":

        design = load_design()
        if design is None:
            return None
        return design["t_start_s"] + s["trajectory"].cruise_offset_days * DAY_S

    text = s["scenario"].start_utc or "2027-01-01T00:00:00"

    try:
        with warnings.catch_warnings():   # ERFA's "dubious year": the window check says it
            warnings.simplefilter("ignore")
            t0 = utc_to_mission(text)
        t0_s = float(t0.sec) + float(t0.frac)
    except Exception:  # astropy raises several types (ValueError, TypeError, ...) on a bad date
        raise ScenarioError(f"{source}: scenario.start_utc: {text!r} is not a UTC date "
                            f"(expected ISO 8601, e.g. 2027-01-01T00:00:00)") from None
    if not math.isfinite(t0_s):
        raise ScenarioError(f"{source}: scenario.start_utc: {text!r} is not a finite date")
    return t0_s


# trajectory kinds (the keys only some of them use say so: `Key.only_for`)
TRAJECTORY_KINDS = ("cruise_to_mars", "static", "oem")


def check_run(s: dict, source: str) -> None:
    """Cross-key checks: run size, ephemeris window, bodies, commands."""
    def fail(msg):
        raise ScenarioError(f"{source}: {msg}")

    kind = s["trajectory"].kind
    days, cycle_s = s["scenario"].days, s["filter"].cycle_s
    n_cycles = days * DAY_S / cycle_s
    if n_cycles > MAX_CYCLES:
        fail(f"scenario.days: {days} days at filter.cycle_s = {cycle_s} s is {n_cycles:.0f} "
             f"cycles, above the limit {MAX_CYCLES}")
    up = s["uploads"]
    for key in ("interval_days_ms", "interval_days_fd"):
        n_up = days / getattr(up, key) * len(s["schedule"].pulsars)
        if up.enabled and n_up > MAX_UPLOADS:
            fail(f"uploads.{key}: {getattr(up, key)} days gives {n_up:.0f} uploads in "
                 f"{days} days, above the limit {MAX_UPLOADS}")
    if s["schedule"].min_events > s["schedule"].dwell_buffer_events:
        fail(f"schedule.min_events: {s['schedule'].min_events} is above "
             f"schedule.dwell_buffer_events = {s['schedule'].dwell_buffer_events}")
    _check_commands(s, fail)

    check_ground(s, fail)
    t0_s = run_start_s(s, source)
    if t0_s is not None:
        _check_window(s, t0_s, fail)
        if kind == "static":
            _check_bodies(s, t0_s, fail)


def _check_commands(s: dict, fail) -> None:
    days, scheduled = s["scenario"].days, s["schedule"].pulsars
    for i, (day, name, pulsar) in enumerate(s["uploads"].commands):
        where = f"uploads.commands[{i}]"
        if not day < days:
            fail(f"{where}.day: {day} is not inside the run (scenario.days = {days})")
        needs = name in ("clear_suspect", "skip_pulsar", "unskip_pulsar")
        if needs and not pulsar:
            fail(f"{where}.pulsar: command {name!r} needs a pulsar")
        if not needs and pulsar:
            fail(f"{where}.pulsar: command {name!r} takes no pulsar, got {pulsar!r}")
        if pulsar and pulsar not in scheduled:
            fail(f"{where}.pulsar: {pulsar!r} is not scheduled (schedule.pulsars = "
                 f"{', '.join(scheduled)})")
    n_dwells = days * DAY_S / (s["schedule"].dwell_s + s["schedule"].slew_s)
    for i in s["faults"].outlier_dwells:
        if i >= n_dwells:
            fail(f"faults.outlier_dwells: dwell {i} is after the run's last (about "
                 f"{int(n_dwells)} dwells in {days} days)")


def _check_window(s: dict, t0_s: float, fail) -> None:
    lo, hi = _onboard_window_s()
    margin_s = truth_margin_s(s["filter"].cycle_s, s["schedule"].dwell_s)
    t_end_s = t0_s + s["scenario"].days * DAY_S + margin_s
    if t0_s < lo or t_end_s > hi:
        start_jd, end_jd = JD_J2000 + t0_s / DAY_S, JD_J2000 + t_end_s / DAY_S
        fail(f"scenario.start_utc/scenario.days: the run spans JD {start_jd:.2f} .. {end_jd:.2f} "
             f"TDB (with {margin_s:.0f} s margin), outside the onboard ephemeris window JD "
             f"{ONBOARD_START_JD} .. {ONBOARD_END_JD} (2026-01-01 .. 2032-01-01 TDB)")


def _check_bodies(s: dict, t0_s: float, fail) -> None:
    r_m = ecliptic_to_icrf(np.array(s["trajectory"].position_au) * AU_M)
    eph = default_de421()
    t = MissionTime.from_seconds(t0_s)
    for body, radius_km in BODY_RADII_KM.items():
        rb = np.asarray(eph.position(body, t), dtype=float).reshape(3)
        d_km = float(np.linalg.norm(r_m - rb)) / 1e3
        if d_km <= radius_km:
            fail(f"trajectory.position_au: {list(s['trajectory'].position_au)} is inside the "
                 f"{body} at the start ({d_km:.0f} km from its centre, radius {radius_km:g} km)")
