"""summary.json's `world` block: what the truth of a run was made of, so that a reader of any
figure knows which world it comes from (realistic or idealised) and what the truth still shares
with the flight software (a blind spot no figure of that run can show).

Built from the run's specs alone (`sim.truth.spec.TruthSpec`, `sim.ground.spec.GroundSpec`), so
the same scenario always writes the same block; the per-seed draws (clock factor, ephemeris
offsets, distances) are in the world, not here.
"""

from __future__ import annotations

# what the truth computes with the flight's own formula or data, whatever the world (issue 21):
# a figure of this run cannot reveal an error in any of these
SHARED_WITH_FLIGHT = (
    "craft-to-SSB light time: Roemer, parallax and the Sun's Shapiro delay from the project's "
    "own code (sim/truth/light_time.py), the same formula and constants as "
    "flightnav/barycentre.py",
    "proper time: the same expression for the rate dTDB/dtau, w - L_B - L_B w, in the truth "
    "(sim/truth/dynamics.py) as in the flight (flightnav/dynamics.py)",
    "planetary ephemeris: DE421 on both sides, up to the truth's stated offsets",
    "photon profiles: one energy-independent profile per pulsar for the photons and the ground's "
    "template",
    "glitch epochs known exactly to the ground",
)


def _clock(truth) -> dict:
    m = truth.mismatch
    if truth.oscillator and not m.idealised:
        return {"truth": f"named class {truth.oscillator!r}: power-law noise with aging from "
                         "allantools' Kasdin-Walter generator on its own 60 s grid "
                         "(sim/truth/power_law_clock.py)"}
    factor = ("" if m.idealised or m.clock_factor_max == 1.0 else
              f" times a factor drawn per seed, log-uniform in [1/{m.clock_factor_max:g}, "
              f"{m.clock_factor_max:g}]")
    return {"truth": f"two-state (h0, h-2) model of [clock]{factor}, sampled on the filter's "
                     f"{truth.clock_grid_step_s:g} s cycle with the filter's Q formula"}


def _ephemeris(m) -> str:
    if m.idealised or not any(m.ephemeris_offset_km.values()):
        return "DE421, as the flight's onboard fit"
    sig = ", ".join(f"{b} {km:g}" for b, km in m.ephemeris_offset_km.items())
    return (f"DE421 plus smooth offsets drawn per seed (1 sigma km: {sig}) in the truth's "
            "gravity and delays")


def world_block(truth, ground) -> dict:
    """The `world` block of summary.json for a run of these specs."""
    m, sky = truth.mismatch, truth.sky
    realistic = not m.idealised
    counts = ground.template_counts
    return {
        "kind": "realistic" if realistic else "idealised",
        "ephemeris": _ephemeris(m),
        "light_time": ("the project's own Roemer + parallax + Sun Shapiro code"
                       + (", plus Jupiter's Shapiro delay, which the flight does not model"
                          if realistic and m.jupiter_shapiro else "")),
        "clock": _clock(truth) | {"flight": ground.navigator.noise.oscillator
                                  or "two-state (h0, h-2) model of [clock]"},
        "phase_model": ("PINT on the shipped .par files (sim/truth/pint_phase.py)"
                        if sky.phase_model == "pint" else
                        "the project's own timing model (ephemeris.timing_model) on the shipped "
                        ".par files"),
        "pulsar_noise": bool(sky.pulsar_noise),
        "pulsar_directions": ("catalogue position errors drawn per seed" if sky.astrometric_error
                              else "the catalogue's") + (", moving with their proper motion"
                                                         if sky.proper_motion else ", fixed"),
        "pulsar_distances": ("drawn per seed from the parallax or DM-distance error"
                             if realistic and m.distance_error else "the catalogue's"),
        "templates": (f"folded on the ground from {counts} photons of the true profile"
                      if counts else "the true profiles themselves"),
        "uploads": ("fitted on the ground to simulated TOAs" if ground.uploads.source == "ground_fit"
                    else "the truth's own timing state, aged by the fit latency")
                   if ground.uploads.enabled else "none",
        "shared_with_flight": list(SHARED_WITH_FLIGHT),
    }
