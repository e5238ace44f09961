"""The ground's uplinks of a run: timing models per pulsar at the contact interval, commands."""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from flightnav import interfaces as itf
from flightnav.status import CommandKind, names
from flightnav.cycle_grid import cycle_at_s
from sim.ground.spec import GroundSpec
from sim.ground.template_offset import run_template_offsets
from sim.ground.timing_fit import earn_upload
from sim.truth.seeds import stream
from sim.truth.world import World


def uplink_schedule(ground: GroundSpec, world: World) -> list[tuple[int, object]]:
    """(cycle, item) for every uplink of the run, in delivery order.

    Each pulsar gets a fresh ground fit at the first upload day and then every interval of its
    kind. `[uploads] source`: "truth_state" (`PulsarTruth.ground_model`, no covariance: the
    filter uses its own model-error function; valid from the contact for its window) or
    "ground_fit" (`sim.ground.timing_fit`: TOAs of the truth up to the contact day minus the
    latency, fitted; the upload carries the fit's covariance and red-noise density and is valid
    from its fit epoch; a glitch during the run adds a notice and a fresh fit,
    `_glitch_response`).
    Telecommands of `[uploads] commands` go up on their day (before that day's timing models).
    With finite ground templates (`truth.template_counts`) the ground times each pulsar with the
    template it uploads, so both sources carry that template's zero point (`sim.ground.template_offset`:
    the model's phase is the truth's minus it); at 0 counts nothing is added.
    """
    up = ground.uploads
    cycle_s = ground.cycle_s
    codes = {v: k for k, v in names(CommandKind).items()}
    out = [(cycle_at_s(day * DAY_S, cycle_s), itf.Command(codes[name], pulsar))
           for day, name, pulsar in up.commands]
    for day, dv in up.manoeuvres:
        out.append((cycle_at_s(day * DAY_S, cycle_s),
                    itf.Command(CommandKind.MANOEUVRE, dv_mps=tuple(dv),
                                epoch_s=world.t0_s + day * DAY_S)))
    rng = stream(ground.seed, "ground_fits")
    offsets = run_template_offsets(ground, world) if up.enabled else {}
    for name in ground.pulsars if up.enabled else ():
        kind = world.pulsars[name].kind
        interval = up.interval_days_ms if kind == "ms" else up.interval_days_fd
        validity = up.validity_days_ms if kind == "ms" else up.validity_days_fd
        day = up.first_upload_day
        while day < ground.run_days:
            epoch = world.t0 + day * DAY_S
            if up.source == "ground_fit":
                item = _earned(ground, world, name, epoch, validity, rng, offsets.get(name, 0.0))
            else:
                fit = epoch - up.fit_latency_days * DAY_S
                model = world.truths[name].ground_model(fit, rng)
                if name in offsets:
                    model = model.with_phase_offset(-offsets[name])
                item = itf.TimingModelUpload(pulsar=name, model=model, fit_epoch=fit,
                                             valid_from=epoch, valid_until=epoch + validity * DAY_S)
            out.append((cycle_at_s(day * DAY_S, cycle_s), item))
            day += interval
    if up.enabled and up.source == "ground_fit":
        for name in ground.pulsars:
            out += _glitch_response(ground, world, name, rng, offsets)
    out.sort(key=lambda ci: ci[0])
    return out


def _glitch_response(ground: GroundSpec, world: World, name: str, rng, offsets: dict):
    """The ground's answer to a glitch during the run (ground_fit only): its next ground TOA
    shows it (a step of 1e-12 F0 is 1 us within 14 days: the MSPs' microglitches stand out at
    once), a glitch notice goes up a latency later (the flight refuses the old model from then),
    and a fresh fit with the glitch in it (two TOAs after it) a cadence after that. The glitch
    epoch is taken as known to the ground (stated simplification)."""
    up = ground.uploads
    timing = up.ground_timing[name]
    validity = up.validity_days_ms if world.pulsars[name].kind == "ms" else up.validity_days_fd
    cadence_s, latency_s, cycle_s = (timing.cadence_days * DAY_S, timing.latency_days * DAY_S,
                                     ground.cycle_s)
    run_end_s = ground.run_days * DAY_S
    out = []
    for t_g, _ in getattr(world.truths[name], "glitches", ()):
        run_s = t_g - world.t0_s
        if not 0.0 <= run_s < run_end_s:
            continue
        seen_s = (np.floor(run_s / cadence_s) + 1.0) * cadence_s   # the next TOA on the grid
        notice_s, refit_s = seen_s + latency_s, seen_s + cadence_s + latency_s
        if notice_s < run_end_s:
            out.append((cycle_at_s(notice_s, cycle_s),
                        itf.GlitchNotice(pulsar=name, epoch=world.t0 + run_s)))
        if refit_s < run_end_s:
            out.append((cycle_at_s(refit_s, cycle_s),
                        _earned(ground, world, name, world.t0 + refit_s, validity, rng,
                                offsets.get(name, 0.0))))
    return out


def _earned(ground: GroundSpec, world: World, name: str, epoch, validity_days, rng,
            template_offset_cycles: float):
    """The upload the ground segment earns for delivery at `epoch` (its fit ends a latency
    before), timed with a template of that zero point (cycles; required: every earned upload
    must carry it, `run_template_offsets`)."""
    pulsar = world.pulsars[name]
    timing = ground.uploads.ground_timing[name]
    up = earn_upload(pulsar, world.truths[name], epoch - timing.latency_days * DAY_S, rng,
                     timing, red_noise=True, template_offset_cycles=template_offset_cycles)
    # valid from its fit epoch: a dwell that straddles the contact (its mid-epoch before it)
    # still has a model (the one it replaces may have expired at its own fit epoch + 90 days)
    return itf.TimingModelUpload(pulsar=name, model=up.model, fit_epoch=up.fit_epoch,
                                 valid_from=up.fit_epoch,
                                 valid_until=epoch + validity_days * DAY_S,
                                 covariance=up.covariance, red_noise_q=up.red_noise_q)
