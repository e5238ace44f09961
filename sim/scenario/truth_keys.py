"""The [truth] section of the scenario schema: the simulated world's own dynamics and sky, and
its deliberate, stated mismatches with what the filter assumes (`sim.truth.mismatch`).

Same form as `sim.scenario.schema.SCHEMA` (key -> (kind, default, check)); kept apart so that the
schema module stays small. `idealised = true` (the default) restores the world of before the
mismatches existed, bit for bit, whatever the mismatch keys below it say; with
`idealised = false` each mismatch key acts, and its "off" value (factor 1, false, 0 km) removes
that one mismatch alone.
"""

from __future__ import annotations

import sim.scenario.limits as lim
from sim.scenario.limits import in_range as _in, vec_norm_below

PHASE_MODELS = ("catalogue", "pint")

TRUTH_KEYS = {
    "cr": (float, 1.3, _in(0, 5)),                   # true radiation-pressure coefficient
    # true: the true SRP scale of each seed is drawn from the filter's prior (`cr` unused)
    "cr_from_prior": (bool, False, None),
    "area_to_mass_m2_kg": (float, 0.01, _in(0, 10, "m^2/kg")),
    # unmodelled acceleration: Gauss-Markov per axis (sigma, tau) plus a constant bias
    "unmodelled_accel_sigma_mps2": (float, 1.0e-10, _in(0, 1e-4, "m/s^2")),
    "unmodelled_accel_tau_s": (float, 86_400.0, _in(1, 1e10, "s")),
    "unmodelled_accel_bias_mps2": ("vec3", (0.0, 0.0, 0.0), vec_norm_below(1e-4, "m/s^2")),
    # impulsive manoeuvres: [[truth.manoeuvres]] day = 40.0, dv_mps = [dx, dy, dz] (ICRF)
    "manoeuvres": ("manoeuvres", (), None),
    # true directions: catalogue + a draw from its errors; moved by proper motion; noise
    "astrometric_error": (bool, True, None),
    "proper_motion": (bool, True, None),
    "pulsar_noise": (bool, True, None),
    # the truth's SSB pulse phase: our catalogue timing model, or PINT on the same .par files
    # (an independent implementation; `sim.truth.pint_phase`; independent of `idealised`)
    "phase_model": (str, "catalogue", lambda v: None if v in PHASE_MODELS
                    else f"must be one of {', '.join(map(repr, PHASE_MODELS))}"),
    # flight TOA templates folded from this many ground counts per pulsar (0: the profile;
    # independent of `idealised`)
    "template_counts": (int, 0, _in(0, lim.MAX_TEMPLATE_COUNTS)),
    # deliberate mismatches (sim.truth.mismatch); idealised = true switches all of them off
    "idealised": (bool, True, None),
    # truth clock h0 / h_-2 = the filter's [clock] ones times a log-uniform factor in [1/f, f]
    "clock_noise_factor_max": (float, 2.0, _in(1, lim.MAX_CLOCK_NOISE_FACTOR)),
    # true distances: 1/PX from the parallax sigma (significant PX), else log-normal (DM)
    "distance_error": (bool, True, None),
    "dm_distance_frac_sigma": (float, 0.2, _in(0, lim.MAX_DM_DISTANCE_FRAC_SIGMA)),
    # truth planet/Sun positions = DE421 + a smooth offset per body of this 1-sigma amplitude
    # (the Moon follows the Earth)
    "ephemeris_error_sun_km": (float, 0.3, _in(0, lim.MAX_EPHEMERIS_ERROR_KM, "km")),
    "ephemeris_error_earth_km": (float, 1.0, _in(0, lim.MAX_EPHEMERIS_ERROR_KM, "km")),
    "ephemeris_error_mars_km": (float, 2.0, _in(0, lim.MAX_EPHEMERIS_ERROR_KM, "km")),
    "ephemeris_error_jupiter_km": (float, 20.0, _in(0, lim.MAX_EPHEMERIS_ERROR_KM, "km")),
    # Jupiter's Shapiro delay in the truth's craft-to-SSB transfer (the flight omits it)
    "jupiter_shapiro": (bool, True, None),
}

# body of the ephemeris offset -> its [truth] key
EPHEMERIS_ERROR_KEYS = {"sun": "ephemeris_error_sun_km", "earth": "ephemeris_error_earth_km",
                        "mars": "ephemeris_error_mars_km",
                        "jupiter": "ephemeris_error_jupiter_km"}
