"""The ground's timing programme as the scenario's [uploads] keys state it (declared in
`sim.scenario.uploads_keys`): its cross-key checks, the programme of each pulsar, and how much
pulsar-noise history the ground's TOAs need.

The TOA noise is per pulsar (the stated GROUND_TIMING table of `sim.ground.timing_fit`, else its
kind's value) unless `ground_toa_sigma_us` gives one value per `schedule.pulsars` entry.
"""

from __future__ import annotations

from sim.ground.timing_fit import GroundTiming, ground_timing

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
