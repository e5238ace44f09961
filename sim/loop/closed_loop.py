"""The closed loop: scenario -> truth -> pulsars -> instrument -> driver -> navigator -> timeline.

One run, start to end:

0. The run's specs (`sim.loop.run_specs.RunSpecs`, from the scenario by `sim.scenario.specs`),
   built once: each part below takes its own spec, never the scenario.
1. The world (`sim.truth.world.build_world`): true trajectory, clock, pulsars and the instrument.
2. The flight software's load (`sim.ground.flight_load`): one JSON-able document (`flightnav.load`),
   from which the navigator is always built, live and in replay alike, so that replay cannot
   take a different path.
3. The ground's uplinks (`sim.ground.uplinks.uplink_schedule`).
4. The cycle loop of `flightnav.cycle`: per cycle, the uplinks due, then the instrument's photons
   for that cycle's window (`sim.truth.photons.PhotonSource`) into the driver, then `nav.step(driver)`.
   The navigator's records are the timeline (`sim.loop.timeline`).
5. Against the truth (`sim.analysis.summary`): state errors, NEES, and the summary figures.

Only step 4's inputs (load, events per cycle, uplinks per cycle) reach the flight software; they
are what `--record` keeps and what `replay` feeds back.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ephemeris.constants import C_MPS, DAY_S
from ephemeris.errors import InputError
from flightnav import interfaces as itf
from flightnav.cycle import run_cycles
from flightnav.cycle_grid import cycle_at_s
from flightnav.load import model_from_text, model_to_text, round_trip_upload, time_from_json
from flightnav.status import MeasCode
from sim.analysis import plots
from sim.analysis.arrival import arrival_products
from sim.analysis.consistency import chi2_interval, chi2_ppf
from sim.analysis.date_axis import utc_of_days
from sim.formats.iso_epochs import utc_isot
from sim.analysis.frame_plots import frame_figures
from sim.analysis.dwell_outcomes import dwell_outcomes
from sim.analysis.dwell_outcomes_plot import dwell_outcomes_figure
from sim.analysis.summary import json_safe, summarise, truth_errors
from sim.analysis.world_block import world_block
from sim.formats.oem import write_oem
from sim.ground.flight_load import flight_load, make_navigator
from sim.ground.uplinks import uplink_schedule
from sim.loop.burns import BurnHost
from sim.loop.instrument_driver import ReplayDriver, SimDriver
from sim.loop.record import Recorder, load_recording
from sim.loop.resets import FaultHost, fault_summary, run_with_faults
from sim.loop.run_specs import RunSpecs
from sim.loop.timeline import timeline_rows, write_timeline, write_truth_errors
from sim.scenario.checks import plain_name
from sim.scenario.schema import Scenario
from sim.scenario.specs import ground_spec, guidance_enabled, truth_spec
from sim.truth.photons import PhotonSource
from sim.truth.world import World, build_world, record_epochs_s


@dataclass
class RunResult:
    specs: RunSpecs
    world: World
    records: np.ndarray
    errors: np.ndarray
    nees: np.ndarray
    summary: dict
    cycle_cpu_us: np.ndarray
    outputs: dict = field(default_factory=dict)   # product name -> path (run_scenario)


def n_cycles_for(scn: Scenario) -> int:
    return cycle_at_s(scn.days * DAY_S, scn.filter.cycle_s)


class _InstrumentHost:
    """The in-process cycle host: each cycle's photons straight into the sim driver."""

    def __init__(self, driver, photons: PhotonSource):
        self.driver = driver
        self.photons = photons

    def begin_cycle(self, k, target, t_start, t_end) -> None:
        self.driver.deliver(k, self.photons.cycle_events(target, t_start, t_end))

    def end_cycle(self, k, record) -> None:
        pass


class _ReplayHost:
    """The replay cycle host: each cycle's recorded events into the replay driver."""

    def __init__(self, driver):
        self.driver = driver

    def begin_cycle(self, k, target, t_start, t_end) -> None:
        self.driver.deliver_cycle(k)

    def end_cycle(self, k, record) -> None:
        pass


def simulate(scn: Scenario, record_path=None, progress=None) -> RunResult:
    """Run a scenario in closed loop; optionally record what the flight software received."""
    wall0 = time.perf_counter()
    specs = RunSpecs(name=scn.name, seed=scn.seed, days=scn.days,
                     timeline_every_s=scn.output.timeline_every_s,
                     guidance_enabled=guidance_enabled(scn), truth=truth_spec(scn),
                     ground=ground_spec(scn), scenario_doc=scn.to_dict())
    return simulate_specs(specs, record_path, progress, wall0)


def simulate_specs(specs: RunSpecs, record_path=None, progress=None,
                   wall0: float | None = None) -> RunResult:
    """Run a run's specs in closed loop; `wall0`: the wall clock the run's wall_s counts from
    (default: now)."""
    wall0 = time.perf_counter() if wall0 is None else wall0
    world = build_world(specs.truth)
    doc = json.loads(json.dumps(flight_load(specs.ground, world)))   # what a recording holds
    nav = make_navigator(doc)
    uplinks = uplink_schedule(specs.ground, world)
    n_cycles = specs.n_cycles
    recorder = Recorder(model_to_text) if record_path else None
    driver = SimDriver(recorder=recorder)
    if recorder is not None:
        for c, item in uplinks:
            recorder.add_uplink(c, item)
        # uplinks go through the model codec, so live and replay hand the navigator the same bits
        uplinks = [(c, round_trip_upload(item)) for c, item in uplinks]
    photons = PhotonSource(specs.truth, world)
    burn_host = BurnHost(_InstrumentHost(driver, photons), nav, world, specs.truth, photons)
    host = FaultHost(burn_host, world, specs.truth.resets, specs.ground)
    records, cpu_us = run_with_faults(nav, doc, n_cycles, uplinks, host, driver, progress)
    if recorder is not None:
        recorder.set_config(doc, scenario=specs.name, seed=specs.seed, n_cycles=n_cycles,
                            days=specs.days, timeline_every_s=specs.timeline_every_s,
                            scenario_toml=specs.scenario_doc)
        recorder.save(record_path)
    truth = world.truth_states(records)
    err, nees_k = truth_errors(records, truth)
    wall_s = time.perf_counter() - wall0
    summary = summarise(specs.name, specs.seed, specs.days, records, err, nees_k, world.t0,
                        wall_s, cpu_us, specs.ground.pulsars)
    _add_manoeuvre_summary(summary, specs.guidance_enabled, world, host.nav, records)
    summary["flight_faults"] = fault_summary(host)
    summary["world"] = world_block(specs.truth, specs.ground)
    names = host.nav.pulsar_names
    summary["dwells_by_pulsar"] = dwell_outcomes(
        records, names, err, [world.pulsars[n].unit_vector_icrf for n in names])
    return RunResult(specs, world, records, err, nees_k, summary, cpu_us)


def _add_manoeuvre_summary(summary, guidance_on: bool, world, nav, records) -> None:
    """summary["arrival"] (guidance on) and the schedule's information counters."""
    if guidance_on:
        summary["arrival"] = arrival_products(world, nav, records)
    elif nav.burns.log:
        summary["burns_commanded_mps"] = [float(np.linalg.norm(e.dv_mps)) for e in nav.burns.log]
    info = nav.schedule.info
    if info is not None:
        summary["schedule_information"] = {"n_choices": info.n_choices,
                                           "n_forced": info.n_forced}


def run_scenario(scn: Scenario, out_dir, record_path=None, plots: bool = True, progress=None):
    """`xnav run`: simulate, then write summary.json, timeline.csv, truth_errors.csv, figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = simulate(scn, record_path=record_path, progress=progress)
    every_s = res.specs.timeline_every_s
    res.outputs = write_flight_products(out, res.records, res.world.t0, every_s, res.specs.name,
                                        res.specs.ground.pulsars)
    write_truth_errors(out / "truth_errors.csv", res.records, res.world.t0, res.errors, res.nees,
                       every_s)
    if plots:
        write_figures(out, res)
    res.summary["wall_s"] = float(res.summary["wall_s"])
    (out / "summary.json").write_text(json.dumps(json_safe(res.summary), indent=2) + "\n")
    return res


def write_flight_products(out, records, t0, every_s: float, name: str, pulsar_names) -> dict:
    """timeline.csv and trajectory.oem (the estimate with its covariance, CCSDS OEM KVN) on the
    timeline's rows: what live runs and replays both write."""
    write_timeline(out / "timeline.csv", records, t0, every_s, pulsar_names)
    rows = timeline_rows(records, t0, every_s)
    paths = {"timeline": str(out / "timeline.csv")}
    if len(rows) >= 2:            # an ephemeris needs two states
        write_oem(out / "trajectory.oem", records[rows], object_name=name.upper())
        paths["oem"] = str(out / "trajectory.oem")
    return paths


def write_figures(out, res: RunResult) -> list:
    rec = res.records
    t_days = (record_epochs_s(rec) - res.world.t0_s) / DAY_S
    meas = rec["meas_code"] != MeasCode.NONE
    has_nis = meas & np.isfinite(rec["meas_nis"])
    acc = rec["meas_code"] == MeasCode.ACCEPTED
    n_acc = int(acc.sum())
    # mission_to_utc_iso's text without importing astropy (sim.formats.iso_epochs)
    dates = utc_of_days(t_days, str(utc_isot(res.world.t0, precision=3)))
    frames = frame_figures(out, record_epochs_s(rec), t_days, dates, rec["x"] + res.errors,
                           res.errors, rec["P"], res.specs.name)
    outcomes = dwell_outcomes_figure(out / "dwell_outcomes.png", t_days, rec,
                                     list(res.summary["dwells_by_pulsar"]), res.specs.name)
    return frames + [outcomes] + plots.run_figures(
        out, t_days, res.errors[:, 0:3] / 1e3, rec["sigma"][:, 0:3] / 1e3,
        res.errors[:, 3:6], rec["sigma"][:, 3:6],
        res.errors[:, itf.IDX_CLOCK_BIAS:itf.IDX_CLOCK_BIAS + 1] / C_MPS * 1e6,
        rec["sigma"][:, itf.IDX_CLOCK_BIAS:itf.IDX_CLOCK_BIAS + 1] / C_MPS * 1e6,
        t_days[has_nis], rec["meas_nis"][has_nis], acc[has_nis],
        nis_bounds=chi2_interval(1, n_acc) if n_acc else None,
        gate=float(chi2_ppf(res.specs.ground.navigator.filter.gate_probability, 1)),
        title=res.specs.name, dates=dates, meas_dates=dates[has_nis])


# ---- replay -------------------------------------------------------------------------------------

def replay_records(recording, progress=None) -> np.ndarray:
    """Run the flight software from a recording alone; returns its navigation records."""
    nav = make_navigator(recording.config)
    driver = ReplayDriver(recording.event_cycles, recording.events)
    uplinks = sorted(recording.uplinks, key=lambda ci: ci[0])
    n_cycles = int(recording.meta["n_cycles"])
    records, _ = run_cycles(nav, n_cycles, uplinks, _ReplayHost(driver), driver, progress)
    return records


def replay_file(path, out_dir=None, progress=None) -> dict:
    """`xnav replay`: timeline.csv from a recording (no truth, no instrument)."""
    rec = load_recording(path, model_from_text)
    records = replay_records(rec, progress)
    name = rec.meta.get("scenario", "recording")
    if not out_dir and plain_name(str(name)):          # the recording's name is the user's input
        raise InputError(f"{path}: scenario name {name!r} in the recording: "
                         f"{plain_name(str(name))}; give --out DIR")
    out = Path(out_dir) if out_dir else Path("out") / f"replay-{name}"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time_from_json(rec.config["config"]["t0"])
    paths = write_flight_products(out, records, t0, float(rec.meta["timeline_every_s"]), name,
                                  rec.config["pulsars"])
    codes = records["meas_code"]
    return {"scenario": name, "seed": rec.meta.get("seed"), "n_cycles": len(records),
            "measurements_accepted": int(np.sum(codes == MeasCode.ACCEPTED)),
            "measurements_rejected_total": int(np.sum((codes != MeasCode.NONE)
                                                      & (codes != MeasCode.ACCEPTED))),
            **paths}
