"""The ground-segment keys of the scenario's [uploads] section (`sim.ground.timing_fit`).

Same form as `sim.scenario.schema.SCHEMA` (key -> (kind, default, check)); kept apart so that the
schema module stays small. The per-kind defaults are the stated programmes of
`sim.ground.timing_fit` (MSP_TIMING, YOUNG_TIMING): the keys override them. The TOA noise is per
pulsar (the stated GROUND_TIMING table, else its kind's value) unless `ground_toa_sigma_us`
gives one value per `schedule.pulsars` entry.
"""

from __future__ import annotations

from sim.ground.timing_fit import MSP_TIMING, YOUNG_TIMING, GroundTiming, ground_timing

UPLOAD_SOURCES = ("truth_state", "ground_fit")


def _in(lo, hi, unit):
    """lo <= v <= hi (sim.scenario.limits calls this module: no import back from it)."""
    def check(v):
        return None if lo <= v <= hi else (f"{v!r} is out of range: must be >= {lo:g} {unit} "
                                           f"and <= {hi:g} {unit}")
    return check


def _source(v):
    return None if v in UPLOAD_SOURCES else f"must be one of {', '.join(UPLOAD_SOURCES)}"


def _sigmas(v):
    return None if all(0 < x <= 1e6 for x in v) else "every value must be in (0, 1e6] us"


GROUND_UPLOAD_KEYS = {
    # truth_state: catalogue + the truth's noise state at the fit epoch (error from the catalogue
    # function); ground_fit: fitted to simulated ground TOAs, error from the fit's covariance
    "source": (str, "truth_state", _source),
    "ground_cadence_days_ms": (float, MSP_TIMING.cadence_days, _in(0.01, 365, "day")),
    "ground_cadence_days_fd": (float, YOUNG_TIMING.cadence_days, _in(0.01, 365, "day")),
    "ground_span_days_ms": (float, MSP_TIMING.span_days, _in(1, 3650, "day")),
    "ground_span_days_fd": (float, YOUNG_TIMING.span_days, _in(1, 3650, "day")),
    "ground_latency_days_ms": (float, MSP_TIMING.latency_days, _in(0, 365, "day")),
    "ground_latency_days_fd": (float, YOUNG_TIMING.latency_days, _in(0, 365, "day")),
    # one per schedule.pulsars entry; empty: the stated per-pulsar table
    "ground_toa_sigma_us": ("floatlist", (), _sigmas),
}

MAX_GROUND_TOAS = 100_000       # per fit: the WLS and red-noise matrices are N x N


def check_ground(s: dict, fail) -> None:
    """Cross-key checks of the ground keys (called by `sim.scenario.limits.check_run`)."""
    up = s["uploads"]
    sig = up.ground_toa_sigma_us
    if sig and len(sig) != len(s["schedule"].pulsars):
        fail(f"uploads.ground_toa_sigma_us: {len(sig)} values for "
             f"{len(s['schedule'].pulsars)} schedule.pulsars (one each, or none)")
    if up.source == "ground_fit" and up.fit_latency_days != 0.0:
        fail("uploads.fit_latency_days: truth_state only; with source = \"ground_fit\" the "
             "latency is ground_latency_days_ms / _fd")
    for kind in ("ms", "fd"):
        n = getattr(up, f"ground_span_days_{kind}") / getattr(up, f"ground_cadence_days_{kind}")
        if n + 1 > MAX_GROUND_TOAS:
            fail(f"uploads.ground_cadence_days_{kind}: {n + 1:.0f} TOAs per fit, above the "
                 f"limit {MAX_GROUND_TOAS}")
        if n < 3:
            fail(f"uploads.ground_span_days_{kind}: fewer than 4 TOAs per fit "
                 "(3 parameters are fitted)")


def scenario_timing(up, pulsar, index: int) -> GroundTiming:
    """The ground programme of `pulsar` (the `index`-th of schedule.pulsars) from [uploads]."""
    kind = "ms" if pulsar.kind == "ms" else "fd"
    sigma_s = (up.ground_toa_sigma_us[index] * 1e-6 if up.ground_toa_sigma_us
               else ground_timing(pulsar).toa_sigma_s)
    return GroundTiming(cadence_days=getattr(up, f"ground_cadence_days_{kind}"),
                        toa_sigma_s=sigma_s, span_days=getattr(up, f"ground_span_days_{kind}"),
                        latency_days=getattr(up, f"ground_latency_days_{kind}"))


def ground_history_days(scn) -> float:
    """How far before the run the truth's pulsar noise must exist for the ground's TOAs."""
    up = scn.uploads
    if up.source != "ground_fit":
        return 0.0
    return max(up.ground_span_days_ms + up.ground_latency_days_ms,
               up.ground_span_days_fd + up.ground_latency_days_fd)
