"""What the ground knows and sends (`sim.ground.flight_load`, `sim.ground.uplinks`, the ground's
templates and state uplinks): its inputs, units in the names.

Built once per run from a scenario (`sim.scenario.specs.ground_spec`); the ground never sees the
scenario itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from flightnav.config import NavigatorConfig


@dataclass(frozen=True)
class InitialKnowledge:
    """The a priori 1-sigma errors the ground hands the flight (the initial covariance, and the
    draw of the initial estimate and of each state uplink)."""

    pos_sigma_km: float
    vel_sigma_mps: float
    clock_bias_sigma_us: float
    clock_drift_sigma_ppb: float
    srp_scale_sigma: float
    draw_initial_error: bool       # false: the initial estimate is the truth


@dataclass(frozen=True)
class UploadPlan:
    """The ground's contacts: timing models per pulsar, telecommands, commanded burns."""

    enabled: bool
    source: str                    # "truth_state" or "ground_fit"
    first_upload_day: float
    interval_days_ms: float        # millisecond pulsars
    interval_days_fd: float        # fast-decaying models (Crab, young)
    validity_days_ms: float
    validity_days_fd: float
    fit_latency_days: float        # truth_state: age of the fit when uploaded
    ground_timing: dict            # ground_fit: pulsar name -> sim.ground.timing_fit.GroundTiming
    commands: tuple                # ((day, command name, pulsar or ""), ...)
    manoeuvres: tuple              # ((day, (dx, dy, dz) m/s ICRF), ...)


@dataclass(frozen=True)
class GroundSpec:
    seed: int
    run_days: float
    # the flight's configuration; its t0 is the world's, set by `flight_load`
    navigator: NavigatorConfig
    initial: InitialKnowledge
    uploads: UploadPlan
    pulsars: tuple                 # names, in schedule order (the seed streams follow it)
    template_counts: int           # ground counts per flight template (0: the profiles)
    checkpoint_every_days: float   # the cadence the host sets the navigator's checkpoints to
    state_uplink_after_nav_fault_days: float   # < 0: none

    @property
    def cycle_s(self) -> float:
        return self.navigator.cycle_s
