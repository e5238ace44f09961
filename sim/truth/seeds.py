"""Named random streams of a run, all from the scenario seed.

Each part of the world draws from its own stream, ``stream(seed, "clock")``: a generator on
``SeedSequence(seed, spawn_key=(key,))`` with the name's key from `STREAMS`. Keys are fixed
here, never derived from a position in a list, so adding a stream (a new name with a key no
other name uses) changes no existing stream's bits. The first seven keys are those of
``SeedSequence(seed).spawn(7)``, the order the streams were first drawn in, so runs from before
the names existed are reproduced bit for bit.
"""

from __future__ import annotations

import numpy as np

# name -> spawn key. Never renumber; a new stream takes the next unused key.
STREAMS = {
    "clock": 0,            # true onboard oscillator noise
    "pulsars": 1,          # pulsars' intrinsic timing noise (one child per pulsar)
    "ground_fits": 2,      # the ground's timing-model fits (uplinks)
    "photons": 3,          # instrument photon events
    "initial_error": 4,    # the navigator's initial estimate error
    "accel_noise": 5,      # unmodelled Gauss-Markov acceleration of the truth
    "astrometry": 6,       # true pulsar directions about the catalogue's
    "manoeuvre_execution": 7,  # executed delta-v about the commanded (sim.truth.burn_execution)
    "state_uplink": 8,     # the ground's state uplinks (cold start, after a navigation fault)
    "truth_mismatch": 9,   # deliberate truth/filter mismatches (sim.truth.mismatch)
    "ground_templates": 10,  # the ground's folded template photons (one child per pulsar)
    "truth_srp": 11,       # the true SRP scale drawn from the filter's prior (truth.cr_from_prior)
}


def seed_sequence(seed: int, name: str) -> np.random.SeedSequence:
    """The SeedSequence of stream `name` (KeyError naming the known streams if unknown)."""
    if name not in STREAMS:
        raise KeyError(f"seed stream {name!r} unknown; known: {', '.join(STREAMS)}")
    return np.random.SeedSequence(seed, spawn_key=(STREAMS[name],))


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of stream `name` of a run with scenario seed `seed`."""
    return np.random.default_rng(seed_sequence(seed, name))
