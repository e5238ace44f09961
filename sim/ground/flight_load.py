"""The flight software's load from a scenario: configuration, initial estimate and covariance.

`navigator_config` maps the scenario's filter, clock, schedule and upload keys onto
`flightnav.config.NavigatorConfig`; `flight_load` adds the initial estimate (the truth plus an
error drawn from the a priori sigmas: the one place the sim's truth reaches the load), the TOA
templates when the ground earns them from finite counts (`truth.template_counts`), and writes
the load document (`flightnav.load`). `make_navigator` is the host's side: it reads the catalogue
and the onboard ephemeris and builds the navigator from the document alone, live and in replay.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import C_MPS, DAY_S
from flightnav import config as fc
from flightnav import interfaces as itf
from flightnav.load import build_navigator, load_document
from sim.scenario.schema import Scenario
from sim.truth.seeds import stream
from sim.truth.world import World, epoch_record


def navigator_config(scn: Scenario, t0) -> fc.NavigatorConfig:
    """The navigator configuration a scenario asks for, starting at `t0` (MissionTime)."""
    f, ck, s, up = scn.filter, scn.clock, scn.schedule, scn.uploads
    return fc.NavigatorConfig(
        t0=t0, cycle_s=f.cycle_s,
        filter=fc.FilterConfig(
            gate_probability=f.gate_probability, estimate_srp_scale=f.estimate_srp_scale,
            ambiguity_n_sigma=f.ambiguity_n_sigma, coast_limit_s=f.coast_limit_days * DAY_S,
            direction_error_states=f.direction_error_states,
            direction_error_in_r=f.direction_error_in_r, proper_motion=f.proper_motion),
        noise=fc.ProcessNoiseConfig(
            accel_psd_m2_s3=f.process_noise_accel_psd_m2_s3, clock_h0_s=ck.h0_s,
            clock_h_minus2_hz=ck.h_minus2_hz, srp_scale_psd_1_s=f.srp_scale_psd_1_s),
        dynamics=fc.DynamicsConfig(step_s=f.step_s, cr_apriori=f.cr_apriori,
                                   area_to_mass_m2_kg=f.area_to_mass_m2_kg,
                                   srp_scale_apriori=1.0,
                                   propagate_per_dwell=f.propagate_per_dwell),
        schedule=fc.ScheduleConfig(
            pulsars=tuple(s.pulsars), dwell_s=s.dwell_s, slew_s=s.slew_s, order=s.order,
            dwell_buffer_events=s.dwell_buffer_events, min_events=s.min_events,
            sun_exclusion_deg=s.sun_exclusion_deg, max_holdoff_dwells=s.max_holdoff_dwells),
        guidance=_guidance(scn),
        timing=fc.TimingConfig(validity_ms_s=up.validity_days_ms * DAY_S,
                               validity_fd_s=up.validity_days_fd * DAY_S,
                               suspect_after_rejections=f.suspect_after_rejections))


def _guidance(scn: Scenario) -> fc.GuidanceConfig:
    from sim.ground.guidance_load import guidance_config
    from sim.truth.cruise_design import load_design

    design = load_design() if scn.trajectory.kind == "cruise_to_mars" else None
    return guidance_config(scn, design)


def initial_sigmas(scn: Scenario) -> np.ndarray:
    """A priori 1-sigma of each navigation state (SI / m units of `flightnav.interfaces`)."""
    f = scn.filter
    sig = np.zeros(itf.NAV_STATE_DIM)
    sig[itf.IDX_R] = f.initial_pos_sigma_km * 1e3
    sig[itf.IDX_V] = f.initial_vel_sigma_mps
    sig[itf.IDX_CLOCK_BIAS] = C_MPS * f.initial_clock_bias_sigma_us * 1e-6
    sig[itf.IDX_CLOCK_DRIFT] = C_MPS * f.initial_clock_drift_sigma_ppb * 1e-9
    sig[itf.IDX_SRP_SCALE] = f.initial_srp_scale_sigma
    return sig


def flight_load(scn: Scenario, world: World) -> dict:
    """The navigator's construction as a JSON-able load document: config, x0, P0."""
    rng = stream(scn.seed, "initial_error")
    x_true = world.truth_states(epoch_record(world.t0))[0]
    sig = initial_sigmas(scn)
    x0 = x_true.copy()
    draw = rng.standard_normal(itf.NAV_STATE_DIM)
    if scn.filter.draw_initial_error:
        x0[:8] = x_true[:8] + sig[:8] * draw[:8]
    # the SRP scale's a priori is the nominal 1: its error is the truth's own departure from it
    x0[itf.IDX_SRP_SCALE] = 1.0
    return load_document(navigator_config(scn, world.t0), x0, np.diag(sig ** 2),
                         templates=ground_templates(scn, world))


def ground_templates(scn: Scenario, world: World):
    """{pulsar: template samples} the ground folds from `truth.template_counts` photons of each
    pulsar's true profile (`sim.ground.templates.scenario_ground_templates`), or None (0 counts:
    the flight uses the profiles)."""
    from sim.ground.templates import scenario_ground_templates

    templates = scenario_ground_templates(scn, world)
    if templates is None:
        return None
    return {name: tmpl.samples for name, tmpl in templates.items()}


def make_navigator(doc: dict):
    """The flight software, built from its load document alone (live and replay alike)."""
    from ephemeris.onboard import OnboardEphemeris
    from ephemeris.pulsars import load_catalogue

    return build_navigator(doc, load_catalogue(), OnboardEphemeris.load_default())
