"""The [uploads] table: what the ground sends the craft (timing models, telecommands, burns).

The per-kind defaults of the ground_* keys are the stated programmes of `sim.ground.timing_fit`
(MSP_TIMING, YOUNG_TIMING), which the keys override (`sim.scenario.ground_keys`).
"""

from __future__ import annotations

import sim.scenario.limits as lim
from ephemeris.constants import DAY_S
from flightnav.config import NavigatorConfig
from sim.ground.timing_fit import MSP_TIMING, YOUNG_TIMING
from sim.scenario.checks import one_of
from sim.scenario.key import Key, Section

UPLOAD_SOURCES = ("truth_state", "ground_fit")
_TIMING = NavigatorConfig().timing      # the validity windows' defaults

UPLOADS = Section("Ground contacts: fresh timing models (and telecommands) sent to the craft.", {
    "enabled": Key(bool, True, "-", meaning="ground contacts send timing models"),
    "first_upload_day": Key(float, 0.0, "day", lo=0, hi=lim.MAX_DAYS,
                            meaning="day of the first contact"),
    "interval_days_ms": Key(float, 90.0, "day", lo=lim.MIN_INTERVAL_DAYS, hi=lim.MAX_DAYS,
                            meaning="contact interval for millisecond pulsars"),
    "interval_days_fd": Key(float, 3.0, "day", lo=lim.MIN_INTERVAL_DAYS, hi=lim.MAX_DAYS,
                            meaning="contact interval for fast-decaying models (Crab, young "
                                    "pulsars)"),
    "validity_days_ms": Key(float, _TIMING.validity_ms_s / DAY_S, "day",
                            lo=lim.MIN_INTERVAL_DAYS, hi=3650,
                            meaning="validity window of a millisecond-pulsar model"),
    "validity_days_fd": Key(float, _TIMING.validity_fd_s / DAY_S, "day",
                            lo=lim.MIN_INTERVAL_DAYS, hi=3650,
                            meaning="validity window of a fast-decaying model"),
    "fit_latency_days": Key(float, 0.0, "day", lo=0, hi=365,
                            meaning="truth_state: age of the ground fit when it is uploaded (must "
                                    "be 0 with ground_fit)"),
    "source": Key(str, "truth_state", "-", check=one_of(*UPLOAD_SOURCES, quoted=False),
                  meaning="`truth_state` (the catalogue model plus the truth's exact noise state "
                          "at the fit epoch and a 100 ns / 1e-15 fit error; the filter's model "
                          "error from the catalogue's timing_model_error_s) or `ground_fit` (a "
                          "weighted least-squares fit of phase, F0, F1 to simulated ground TOAs of "
                          "the truth; the upload carries the fit's covariance and red-noise "
                          "density, and the filter's model error comes from them)"),
    "ground_cadence_days_ms": Key(float, MSP_TIMING.cadence_days, "day", lo=0.01, hi=365,
                                  meaning="ground_fit: TOA cadence of the ground's timing of a "
                                          "millisecond pulsar"),
    "ground_cadence_days_fd": Key(float, YOUNG_TIMING.cadence_days, "day", lo=0.01, hi=365,
                                  meaning="ground_fit: TOA cadence, young pulsars"),
    "ground_span_days_ms": Key(float, MSP_TIMING.span_days, "day", lo=1, hi=3650,
                               meaning="ground_fit: span of ground TOAs in one fit, millisecond "
                                       "pulsars"),
    "ground_span_days_fd": Key(float, YOUNG_TIMING.span_days, "day", lo=1, hi=3650,
                               meaning="ground_fit: span of ground TOAs, young pulsars"),
    "ground_latency_days_ms": Key(float, MSP_TIMING.latency_days, "day", lo=0, hi=365,
                                  meaning="ground_fit: last TOA of the fit to delivery (the "
                                          "contact day), millisecond pulsars"),
    "ground_latency_days_fd": Key(float, YOUNG_TIMING.latency_days, "day", lo=0, hi=365,
                                  meaning="ground_fit: fit to delivery, young pulsars"),
    "ground_toa_sigma_us": Key("floatlist", (), "us", lo=0, hi=1e6, lo_open=True,
                               meaning="ground_fit: white TOA noise, one value per "
                                       "`schedule.pulsars` entry; empty: the stated table "
                                       "(B1937+21 0.2, J0437-4715 0.1, B1821-24 1.0, other "
                                       "millisecond pulsars 1.0, young 20)"),
    "commands": Key("commands", (), "day", required_for=(),
                    meaning="telecommands, `[[uploads.commands]]` tables with `day`, `command` "
                            "(suspend_observations, resume_observations, clear_suspect, "
                            "skip_pulsar, unskip_pulsar) and, for the last three, `pulsar`"),
    # the truth flies a commanded burn with the execution errors of [guidance]
    "manoeuvres": Key("manoeuvres", (), "day, m/s", required_for=(),
                      meaning="commanded burns, `[[uploads.manoeuvres]]` tables with `day` and "
                              "`dv_mps` (ICRF): uplinked on the day, burnt at the first cycle "
                              "boundary from it"),
})
