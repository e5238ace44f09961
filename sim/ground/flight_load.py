"""The flight software's load from the ground's spec: configuration, initial estimate and
covariance.

`flight_load` takes the navigator configuration of the ground's spec (`sim.ground.spec`,
built from a scenario by `sim.scenario.specs`), starts it at the world's t0, adds the initial
estimate (the truth plus an error drawn from the a priori sigmas: the one place the sim's truth
reaches the load), the TOA templates when the ground earns them from finite counts
(`truth.template_counts`), and writes the load document (`flightnav.load`). `make_navigator` is
the host's side: it reads the catalogue and the onboard ephemeris and builds the navigator from
the document alone, live and in replay.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ephemeris.constants import C_MPS
from ephemeris.onboard import OnboardEphemeris
from ephemeris.pulsars import load_catalogue
from flightnav import interfaces as itf
from flightnav.load import build_navigator, load_document
from sim.ground.spec import GroundSpec, InitialKnowledge
from sim.ground.templates import run_ground_templates
from sim.truth.seeds import stream
from sim.truth.world import World, epoch_record


def initial_sigmas(initial: InitialKnowledge) -> np.ndarray:
    """A priori 1-sigma of each navigation state (SI / m units of `flightnav.interfaces`)."""
    sig = np.zeros(itf.NAV_STATE_DIM)
    sig[itf.IDX_R] = initial.pos_sigma_km * 1e3
    sig[itf.IDX_V] = initial.vel_sigma_mps
    sig[itf.IDX_CLOCK_BIAS] = C_MPS * initial.clock_bias_sigma_us * 1e-6
    sig[itf.IDX_CLOCK_DRIFT] = C_MPS * initial.clock_drift_sigma_ppb * 1e-9
    sig[itf.IDX_SRP_SCALE] = initial.srp_scale_sigma
    return sig


def flight_load(ground: GroundSpec, world: World) -> dict:
    """The navigator's construction as a JSON-able load document: config, x0, P0."""
    rng = stream(ground.seed, "initial_error")
    x_true = world.truth_states(epoch_record(world.t0))[0]
    sig = initial_sigmas(ground.initial)
    x0 = x_true.copy()
    draw = rng.standard_normal(itf.NAV_STATE_DIM)
    if ground.initial.draw_initial_error:
        x0[:8] = x_true[:8] + sig[:8] * draw[:8]
    # the SRP scale's a priori is the nominal 1: its error is the truth's own departure from it
    x0[itf.IDX_SRP_SCALE] = 1.0
    config = dataclasses.replace(ground.navigator, t0=world.t0)
    return load_document(config, x0, np.diag(sig ** 2), templates=ground_templates(ground, world))


def ground_templates(ground: GroundSpec, world: World):
    """{pulsar: template samples} the ground folds from `truth.template_counts` photons of each
    pulsar's true profile (`sim.ground.templates.run_ground_templates`), or None (0 counts:
    the flight uses the profiles)."""
    templates = run_ground_templates(ground, world)
    if templates is None:
        return None
    return {name: tmpl.samples for name, tmpl in templates.items()}


def make_navigator(doc: dict):
    """The flight software, built from its load document alone (live and replay alike)."""
    return build_navigator(doc, load_catalogue(), OnboardEphemeris.load_default())
