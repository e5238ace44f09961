"""What each scenario key means: unit and one-line meaning, keyed by "section.key".

Kept apart from the schema (`sim.scenario.schema.SCHEMA`, which owns kinds, defaults and checks) so
that the two can change independently; `sim.scenario.doc` joins them into `docs/scenarios.md`,
and `tests/test_docs_scenarios.py` fails when a schema key has no entry here or an entry names
a key the schema no longer has. Units: "-" for a pure number, a flag, a name or a list of names.
"""

from __future__ import annotations

SECTION_DOCS: dict[str, str] = {
    "scenario": "What the run is: its name, length, seed and start epoch.",
    "trajectory": "The craft's true trajectory: the Earth-Mars cruise, a static start with "
                  "straight-line motion (the paper's fixed points), or your own mission design "
                  "from a CCSDS OEM file.",
    "truth": "The simulated world's own dynamics and sky, which differ from what the filter "
             "assumes.",
    "filter": "What the onboard navigator assumes and how it is tuned (its a priori knowledge, "
              "process noise, gate, cycle and step).",
    "clock": "The craft's oscillator: initial bias and drift, and its noise as Allan-variance "
             "coefficients.",
    "instrument": "The simulated X-ray instrument.",
    "schedule": "Which pulsars the navigator observes, for how long and in what order.",
    "uploads": "Ground contacts: fresh timing models (and telecommands) sent to the craft.",
    "faults": ("Injected faults: instrument gaps, dwells whose photon times are shifted, "
               "flight-computer resets (restore from a checkpoint or cold start)."),
    "output": "What the run writes.",
    "guidance": "Onboard trajectory-correction manoeuvres (TCMs) to the Mars B-plane, and the "
                "execution errors of every burn.",
}

KEY_DOCS: dict[str, tuple[str, str]] = {
    # [scenario]
    "scenario.name": ("-", "name of the run; the output folder is out/<name>/"),
    "scenario.description": ("-", "free text, copied into summary.json"),
    "scenario.seed": ("-", "seed of every random draw of the run (same seed, same bits)"),
    "scenario.days": ("day", "length of the run"),
    "scenario.start_utc": ("UTC ISO 8601", "start epoch; empty: the trajectory's own start "
                           "(cruise) or 2027-01-01"),
    # [trajectory]
    "trajectory.kind": ("-", "`cruise_to_mars` (the designed Earth-Mars cruise under the truth's "
                        "forces), `static` (initial state below, then straight-line motion) or "
                        "`oem` (the truth flies the states of `oem_file`; the `[truth]` forces "
                        "do not apply and `truth.manoeuvres` is refused)"),
    "trajectory.position_au": ("AU", "static: initial position, ecliptic J2000 axes, SSB origin"),
    "trajectory.velocity_kms": ("km/s", "static: velocity, ecliptic J2000 axes"),
    "trajectory.cruise_offset_days": ("day", "cruise: days after the trajectory's own start "
                                      "(Earth sphere-of-influence exit) at which the run starts; "
                                      "oem without `start_utc`: days after the file's first "
                                      "epoch"),
    "trajectory.oem_file": ("-", "oem: CCSDS OEM 2.0 file (KVN or XML; one segment; CENTER_NAME "
                            "SOLAR SYSTEM BARYCENTER or SUN; REF_FRAME ICRF or EME2000; "
                            "TIME_SYSTEM TDB; LAGRANGE interpolation) relative to the scenario "
                            "file; it must cover the run plus two cycles and a dwell"),
    # [truth]
    "truth.cr": ("-", "true radiation-pressure coefficient (the filter assumes "
                 "`filter.cr_apriori`)"),
    "truth.area_to_mass_m2_kg": ("m^2/kg", "true area-to-mass ratio for radiation pressure"),
    "truth.cr_from_prior": ("-", "true: each seed's true radiation-pressure scale (true Cr x "
                            "area-to-mass over the filter's) is drawn from the filter's prior, "
                            "N(1, `filter.initial_srp_scale_sigma`), stream \"truth_srp\", and "
                            "`cr` is not used; an ensemble then samples the prior the filter "
                            "assumes instead of sharing one SRP error in every run"),
    "truth.unmodelled_accel_sigma_mps2": ("m/s^2", "unmodelled acceleration, first-order "
                                          "Gauss-Markov per axis: steady-state 1 sigma"),
    "truth.unmodelled_accel_tau_s": ("s", "time constant of that Gauss-Markov process"),
    "truth.unmodelled_accel_bias_mps2": ("m/s^2", "constant unmodelled acceleration per axis "
                                         "(outgassing, thermal recoil), ICRF"),
    "truth.manoeuvres": ("day, m/s", "impulsive manoeuvres, `[[truth.manoeuvres]]` tables with "
                         "`day` and `dv_mps = [dx, dy, dz]` (ICRF)"),
    "truth.astrometric_error": ("-", "true pulsar directions differ from the catalogue's by a "
                                "draw from its position errors"),
    "truth.proper_motion": ("-", "true pulsar directions move with their catalogue proper "
                            "motion from POSEPOCH (false: fixed at POSEPOCH, the old world)"),
    "truth.pulsar_noise": ("-", "each pulsar's intrinsic timing noise (from the catalogue) on "
                           "or off"),
    "truth.phase_model": ("-", "the truth's SSB pulse phase (spin, binary) before its noise: "
                          "`catalogue` (our `ephemeris.timing_model` on the shipped .par) or "
                          "`pint` (PINT on the same .par files, tabulated and cached per 64-day "
                          "block in `$XNAV_CACHE_DIR`, default `~/.cache/xnav`; "
                          "`sim/truth/pint_phase.py`)"),
    "truth.idealised": ("-", "true: the idealised world (truth clock = `[clock]`, catalogue "
                        "distances, DE421, no Jupiter Shapiro delay), whatever the mismatch keys "
                        "below say; false: those mismatches act (`sim/truth/mismatch.py`)"),
    "truth.clock_noise_factor_max": ("-", "truth clock `h0_s` and `h_minus2_hz` are the filter's "
                                     "`[clock]` ones times a factor drawn per seed, log-uniform "
                                     "in [1/f, f]; 1: equal"),
    "truth.distance_error": ("-", "true pulsar distances drawn per seed: 1/PX from the parallax "
                             "1 sigma when PX is significant, else log-normal about the catalogue "
                             "distance (the flight keeps the catalogue's)"),
    "truth.dm_distance_frac_sigma": ("-", "fractional 1 sigma (log-normal) of a DM or cluster "
                                     "distance in that draw"),
    "truth.ephemeris_error_sun_km": ("km", "truth Sun (SSB-relative) = DE421 + a constant plus a "
                                     "sinusoid at Jupiter's period, drawn per seed at this 1 "
                                     "sigma; in the truth's delay model and gravity (an "
                                     "`oem` truth flies its file: delay model only)"),
    "truth.ephemeris_error_earth_km": ("km", "the same for the Earth (yearly sinusoid); the Moon "
                                       "takes the Earth's offset"),
    "truth.ephemeris_error_mars_km": ("km", "the same for Mars (its 687-day period)"),
    "truth.ephemeris_error_jupiter_km": ("km", "the same for Jupiter (its 4332.6-day period)"),
    "truth.jupiter_shapiro": ("-", "Jupiter's Shapiro delay in the truth's craft-to-SSB transfer "
                              "(the flight does not model it)"),
    "truth.template_counts": ("counts", "the flight TOA template of each pulsar is folded on the "
                              "ground from this many photons drawn from its true profile "
                              "(Fourier series with a Rayleigh-power cut, "
                              "`sim.ground.templates`), and the ground times its uploads "
                              "with it: each upload carries that template's zero point "
                              "(`sim.ground.template_offset`); 0: the true profile itself"),
    # [filter]
    "filter.cr_apriori": ("-", "radiation-pressure coefficient the onboard propagator assumes"),
    "filter.area_to_mass_m2_kg": ("m^2/kg", "area-to-mass ratio the onboard propagator assumes"),
    "filter.estimate_srp_scale": ("-", "estimate a 9th state, a scale factor on the nominal "
                                  "radiation-pressure acceleration"),
    "filter.initial_srp_scale_sigma": ("-", "1 sigma of that scale at the start (nominal 1)"),
    "filter.srp_scale_psd_1_s": ("1/s", "random-walk spectral density of that scale"),
    "filter.initial_pos_sigma_km": ("km", "initial 1-sigma position error per axis (also the "
                                    "initial covariance)"),
    "filter.initial_vel_sigma_mps": ("m/s", "initial 1-sigma velocity error per axis"),
    "filter.initial_clock_bias_sigma_us": ("us", "initial 1-sigma clock bias error"),
    "filter.initial_clock_drift_sigma_ppb": ("1e-9 s/s", "initial 1-sigma clock drift error"),
    "filter.draw_initial_error": ("-", "initial estimate off by a draw from the sigmas above "
                                  "(true) or exactly the truth (false)"),
    "filter.process_noise_accel_psd_m2_s3": ("m^2/s^3", "state-noise compensation: white "
                                             "acceleration spectral density per axis"),
    "filter.gate_probability": ("-", "chi-square(1) gate on the normalised innovation squared: "
                                "probability a consistent measurement passes"),
    "filter.ambiguity_n_sigma": ("-", "refuse a dwell when this many predicted range sigmas "
                                 "reach half a pulse wavelength (c P / 2)"),
    "filter.direction_error_states": ("-", "estimate two constant angle states per pulsar for "
                                      "its direction error"),
    "filter.proper_motion": ("-", "onboard pulsar direction propagated by the proper motion of "
                             "the current uploaded model (else the catalogue) to each dwell"),
    "filter.direction_error_in_r": ("-", "without those states, add (|r| position error)^2 to "
                                    "the measurement variance instead"),
    "filter.cycle_s": ("s", "navigator executive cycle"),
    "filter.step_s": ("s", "fixed propagation step; must divide `cycle_s`"),
    "filter.propagate_per_dwell": ("-", "propagate once per dwell-and-slew interval and read "
                                   "each cycle's state and STM off that segment (false: one "
                                   "propagation per cycle; same results to rounding)"),
    "filter.coast_limit_days": ("day", "no accepted dwell for this long: the navigator reports "
                                "coasting"),
    "filter.suspect_after_rejections": ("-", "consecutive gate rejections after which a "
                                        "pulsar's timing model is marked suspect"),
    # [clock]
    "clock.bias_us": ("us", "true initial clock bias"),
    "clock.drift_ppb": ("1e-9 s/s", "true initial clock drift"),
    "clock.h0_s": ("s", "white frequency noise, S_y(f) = h0"),
    "clock.h_minus2_hz": ("Hz", "random-walk frequency noise, S_y(f) = h_-2 f^-2"),
    # [instrument]
    "instrument.kind": ("-", "`focusing` (telescope, background inside its PSF) or `collimated` "
                        "(background over its whole field)"),
    "instrument.area_cm2": ("cm^2", "effective area"),
    "instrument.time_resolution_ns": ("ns", "photon time quantum; must divide 1 s"),
    "instrument.dead_time_us": ("us", "detector dead time after each event"),
    "instrument.background_scale": ("-", "background over the instrument kind's nominal "
                                    "(1 = nominal)"),
    "instrument.xray_inputs": ("-", "pulsar X-ray fluxes: `table1` (effective inputs inferred "
                               "from the paper's Table 1, sim/data/xray_inputs.toml) or "
                               "`catalogue` (the public catalogue values)"),
    # [schedule]
    "schedule.pulsars": ("-", "pulsars observed, in this order"),
    "schedule.dwell_s": ("s", "length of one dwell on one pulsar (rounded to whole cycles, at "
                         "least two)"),
    "schedule.slew_s": ("s", "slew between dwells, no events (rounded up to whole cycles)"),
    "schedule.order": ("-", "order of the dwells: `round_robin`, or `information` (the "
                       "observable pulsar whose measurement most reduces the predicted "
                       "position covariance, with a hold-off)"),
    "schedule.max_holdoff_dwells": ("-", "information order: most dwells an observable pulsar "
                                    "may go unobserved"),
    "schedule.dwell_buffer_events": ("events", "capacity of the preallocated dwell buffer; "
                                     "events beyond it are counted, not kept"),
    "schedule.min_events": ("events", "fewer events at dwell end: no TOA"),
    "schedule.sun_exclusion_deg": ("deg", "no dwell on a pulsar closer than this to the Sun "
                                   "seen from the craft; its turn passes on (0: no limit)"),
    # [uploads]
    "uploads.enabled": ("-", "ground contacts send timing models"),
    "uploads.first_upload_day": ("day", "day of the first contact"),
    "uploads.interval_days_ms": ("day", "contact interval for millisecond pulsars"),
    "uploads.interval_days_fd": ("day", "contact interval for fast-decaying models (Crab, "
                                 "young pulsars)"),
    "uploads.validity_days_ms": ("day", "validity window of a millisecond-pulsar model"),
    "uploads.validity_days_fd": ("day", "validity window of a fast-decaying model"),
    "uploads.fit_latency_days": ("day", "truth_state: age of the ground fit when it is "
                                 "uploaded (must be 0 with ground_fit)"),
    "uploads.source": ("-", "`truth_state` (the catalogue model plus the truth's exact noise "
                       "state at the fit epoch and a 100 ns / 1e-15 fit error; the filter's "
                       "model error from the catalogue's timing_model_error_s) or `ground_fit` "
                       "(a weighted least-squares fit of phase, F0, F1 to simulated ground "
                       "TOAs of the truth; the upload carries the fit's covariance and "
                       "red-noise density, and the filter's model error comes from them)"),
    "uploads.ground_cadence_days_ms": ("day", "ground_fit: TOA cadence of the ground's "
                                       "timing of a millisecond pulsar"),
    "uploads.ground_cadence_days_fd": ("day", "ground_fit: TOA cadence, young pulsars"),
    "uploads.ground_span_days_ms": ("day", "ground_fit: span of ground TOAs in one fit, "
                                    "millisecond pulsars"),
    "uploads.ground_span_days_fd": ("day", "ground_fit: span of ground TOAs, young pulsars"),
    "uploads.ground_latency_days_ms": ("day", "ground_fit: last TOA of the fit to delivery "
                                       "(the contact day), millisecond pulsars"),
    "uploads.ground_latency_days_fd": ("day", "ground_fit: fit to delivery, young pulsars"),
    "uploads.ground_toa_sigma_us": ("us", "ground_fit: white TOA noise, one value per "
                                    "`schedule.pulsars` entry; empty: the stated table "
                                    "(B1937+21 0.2, J0437-4715 0.1, B1821-24 1.0, other "
                                    "millisecond pulsars 1.0, young 20)"),
    "uploads.commands": ("day", "telecommands, `[[uploads.commands]]` tables with `day`, "
                         "`command` (suspend_observations, resume_observations, clear_suspect, "
                         "skip_pulsar, unskip_pulsar) and, for the last three, `pulsar`"),
    "uploads.manoeuvres": ("day, m/s", "commanded burns, `[[uploads.manoeuvres]]` tables with "
                           "`day` and `dv_mps` (ICRF): uplinked on the day, burnt at the first "
                           "cycle boundary from it"),
    # [guidance]
    "guidance.enabled": ("-", "onboard TCMs on (trajectory.kind = cruise_to_mars only)"),
    "guidance.tcm_days": ("day", "TCM epochs: days after the design's departure (>= 0) or "
                          "before its closest approach (< 0)"),
    "guidance.aim_from_design": ("-", "aim at the design cruise's B-plane (else the two keys "
                                 "below)"),
    "guidance.aim_b_t_km": ("km", "aimed B.T (ecliptic reference)"),
    "guidance.aim_b_r_km": ("km", "aimed B.R (ecliptic reference)"),
    "guidance.target_time": ("-", "also aim at the design's closest-approach epoch"),
    "guidance.dv_max_mps": ("m/s", "largest delta-v one TCM may command"),
    "guidance.max_iter": ("-", "differential-correction iterations per TCM"),
    "guidance.tol_b_m": ("m", "convergence tolerance on B.T and B.R"),
    "guidance.step_days": ("day", "Picard segment of the targeting propagator"),
    "guidance.sigma_mag_frac": ("-", "execution error, 1 sigma: fraction of the burn magnitude"),
    "guidance.sigma_point_mrad": ("mrad", "execution error, 1 sigma: pointing per axis normal "
                                  "to the burn"),
    "guidance.sigma_fixed_mps": ("m/s", "execution error, 1 sigma: fixed, per axis"),
    # [faults]
    "faults.instrument_gaps_days": ("day", "instrument off: list of [start_day, end_day]"),
    "faults.outlier_dwells": ("-", "indices of dwells whose event times are shifted"),
    "faults.outlier_shift_us": ("us", "shift applied to those dwells' event times"),
    "faults.reset_days": ("day", "flight-computer resets: new navigator from the load document, "
                                 "then the checkpoint"),
    "faults.reset_checkpoint": ("-", "at a reset: last (restore the last checkpoint), corrupted "
                                     "(its bytes damaged: refused, cold start), none (cold start)"),
    "faults.checkpoint_every_days": ("day", "checkpoint cadence of the navigator (rounded to "
                                            "whole cycles)"),
    "faults.state_uplink_after_nav_fault_days": ("day", "ground state uplink this long after "
                                                        "a navigation-fault flag (< 0: never)"),
    # [output]
    "output.timeline_every_s": ("s", "navigation rows written to timeline.csv (a whole number "
                                "of cycles; 0 = every cycle), plus every cycle in which a dwell "
                                "ended"),
}
