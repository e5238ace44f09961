"""The ground's uplinks of a run: timing models per pulsar at the contact interval, commands."""

from __future__ import annotations

import numpy as np

from ephemeris.constants import DAY_S
from flightnav import interfaces as itf
from sim.scenario import Scenario
from sim.seeds import stream
from sim.world import World


def uplink_schedule(scn: Scenario, world: World) -> list[tuple[int, object]]:
    """(cycle, item) for every uplink of the run, in delivery order.

    Each pulsar gets a fresh ground fit at the first upload day and then every interval of its
    kind; the model is valid from the upload for its window. `[uploads] source`: "truth_state"
    (`PulsarTruth.ground_model`, no covariance: the filter uses its own model-error function) or
    "ground_fit" (`sim.ground_segment`: TOAs of the truth up to the contact day minus the
    latency, fitted; the upload carries the fit's covariance and red-noise density).
    Telecommands of `[uploads] commands` go up on their day (before that day's timing models).
    With finite ground templates (`truth.template_counts`) the ground times each pulsar with the
    template it uploads, so both sources carry that template's zero point (`sim.template_offset`:
    the model's phase is the truth's minus it); at 0 counts nothing is added.
    """
    up = scn.uploads
    cycle_s = scn.filter.cycle_s
    codes = {v: k for k, v in itf.COMMAND_NAMES.items()}
    out = [(int(np.floor(day * DAY_S / cycle_s + 1e-9)), itf.Command(codes[name], pulsar))
           for day, name, pulsar in up.commands]
    for day, dv in up.manoeuvres:
        out.append((int(np.floor(day * DAY_S / cycle_s + 1e-9)),
                    itf.Command(itf.CMD_MANOEUVRE, dv_mps=tuple(dv),
                                epoch_s=world.t0_s + day * DAY_S)))
    rng = stream(scn.seed, "ground_fits")
    offsets = _template_offsets(scn, world) if up.enabled else {}
    for index, name in enumerate(scn.schedule.pulsars if up.enabled else ()):
        kind = world.pulsars[name].kind
        interval = up.interval_days_ms if kind == "ms" else up.interval_days_fd
        validity = up.validity_days_ms if kind == "ms" else up.validity_days_fd
        day = up.first_upload_day
        while day < scn.days:
            epoch = world.t0 + day * DAY_S
            if up.source == "ground_fit":
                item = _earned(scn, world, name, index, epoch, validity, rng,
                               offsets.get(name, 0.0))
            else:
                fit = epoch - up.fit_latency_days * DAY_S
                model = world.truths[name].ground_model(fit, rng)
                if name in offsets:
                    model = model.with_phase_offset(-offsets[name])
                item = itf.TimingModelUpload(pulsar=name, model=model, fit_epoch=fit,
                                             valid_from=epoch, valid_until=epoch + validity * DAY_S)
            out.append((int(np.floor(day * DAY_S / cycle_s + 1e-9)), item))
            day += interval
    out.sort(key=lambda ci: ci[0])
    return out


def _template_offsets(scn: Scenario, world: World) -> dict:
    from sim.template_offset import scenario_template_offsets

    return scenario_template_offsets(scn, world)


def _earned(scn: Scenario, world: World, name: str, index: int, epoch, validity_days, rng,
            template_offset_cycles: float):
    """The upload the ground segment earns for delivery at `epoch` (its fit ends a latency
    before), timed with a template of that zero point (cycles; required: every earned upload
    must carry it, `_template_offsets`)."""
    from sim.ground_segment import earn_upload
    from sim.scenario_ground import scenario_timing

    pulsar = world.pulsars[name]
    timing = scenario_timing(scn.uploads, pulsar, index)
    up = earn_upload(pulsar, world.truths[name], epoch - timing.latency_days * DAY_S, rng,
                     timing, red_noise=True, template_offset_cycles=template_offset_cycles)
    return itf.TimingModelUpload(pulsar=name, model=up.model, fit_epoch=up.fit_epoch,
                                 valid_from=epoch, valid_until=epoch + validity_days * DAY_S,
                                 covariance=up.covariance, red_noise_q=up.red_noise_q)
