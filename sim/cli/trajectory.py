"""`xnav trajectory`: the default Earth-to-Mars cruise (2026 minimum-C3 transfer), or one designed
for another launch date (`--launch DATE`), optionally written as a CCSDS OEM (`--oem FILE`) that
`[trajectory] kind = "oem"` flies as the truth: the design's arc under the filter's force model
(`sim.truth.flight_model_cruise`), its departure velocity corrected to the same SOI entry."""

from __future__ import annotations

import json
import sys
import warnings

from ephemeris.constants import AU_M, DAY_S

HELP = ("the Earth-to-Mars cruise (2026, or designed for --launch DATE): dates, C3, v-infinity, "
        "closest approach; an OEM and a plot when asked")
DEFAULT_STEP_S = 3600.0


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", "--out", dest="plot", metavar="FILE.png", default=None,
                        help="write the cruise plot to this PNG (none unless asked)")
    parser.add_argument("--launch", default=None, metavar="DATE",
                        help="design the cruise departing Earth at this UTC date (ISO 8601, "
                             "e.g. 2028-11-01): the least-C3 Lambert arc, corrected with the truth "
                             "dynamics (~10 s); default: the cached 2026 design")
    parser.add_argument("--tof-days", type=float, default=None, metavar="DAYS",
                        help="with --launch: this time of flight instead of the least-C3 one")
    parser.add_argument("--oem", default=None, metavar="FILE.oem",
                        help="write the cruise (SOI exit to SOI entry) as a CCSDS OEM (KVN; SSB, ICRF, "
                             "TDB; none unless asked) under the filter's force model (nominal "
                             "Cr, DE421 point masses), corrected to the design's SOI entry")
    parser.add_argument("--step-s", type=float, default=None, metavar="S",
                        help=f"with --oem: seconds between states (default {DEFAULT_STEP_S:g})")
    parser.add_argument("--redesign", action="store_true",
                        help="redo the design (porkchop, Lambert, truth correction) and rewrite the cache")


def _year(date) -> int | None:
    """The year of an ISO 8601 --launch date (None: no date, or no leading year)."""
    text = str(date or "").strip()
    return int(text[:4]) if len(text) >= 4 and text[:4].isdigit() else None


def plot_cruise(cruise, path) -> str:
    """Ecliptic-projection plot of the Sun, Earth and Mars orbits and the cruise, as PNG."""
    # lazy: numpy and the modules below cost ~0.1 s; `xnav --help` imports this module
    import numpy as np
    from ephemeris.frames import icrf_to_ecliptic
    from ephemeris.planets import default_de421
    from sim.analysis.plots import agg_pyplot

    plt = agg_pyplot()
    de = default_de421()

    def ecl(r):
        return icrf_to_ecliptic(r) / AU_M

    t_c = np.linspace(cruise.t_start_s, cruise.t_end_s, 2000)
    rs = de.posvel("sun", t_c)[0]
    r_c = ecl(cruise.trajectory.state(t_c)[0] - rs)
    t_e = cruise.t_start_s + np.linspace(0.0, 365.25, 400) * DAY_S
    t_m = cruise.t_start_s + np.linspace(0.0, 687.0, 600) * DAY_S
    r_e = ecl(de.posvel("earth", t_e)[0] - de.posvel("sun", t_e)[0])
    r_m = ecl(de.posvel("mars", t_m)[0] - de.posvel("sun", t_m)[0])
    e0 = ecl(de.posvel("earth", cruise.t_start_s)[0] - de.posvel("sun", cruise.t_start_s)[0])
    m1 = ecl(de.posvel("mars", cruise.t_end_s)[0] - de.posvel("sun", cruise.t_end_s)[0])
    s = cruise.summary()
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(r_e[:, 0], r_e[:, 1], color="tab:blue", lw=0.8, label="Earth orbit")
    ax.plot(r_m[:, 0], r_m[:, 1], color="tab:red", lw=0.8, label="Mars orbit")
    ax.plot(r_c[:, 0], r_c[:, 1], color="k", lw=1.5, label="cruise (truth)")
    ax.plot([0], [0], "o", color="gold", ms=12, label="Sun")
    ax.plot(e0[0], e0[1], "o", color="tab:blue", label=f"Earth at SOI exit {s['cruise_start_utc'][:10]}")
    ax.plot(m1[0], m1[1], "o", color="tab:red", label=f"Mars at SOI entry {s['cruise_end_utc'][:10]}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (AU, ecliptic J2000, heliocentric)")
    ax.set_ylabel("y (AU)")
    ax.set_title(f"Earth-Mars cruise: C3 {s['c3_km2s2']:.2f} km$^2$/s$^2$, "
                 f"{s['tof_days']:.0f} d, closest approach {s['closest_approach_km']:.0f} km")
    ax.grid(alpha=0.3)
    ax.legend(loc="center", bbox_to_anchor=(0.5, 0.3), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def run(args) -> int:
    from sim.truth import cruise_design as design  # lazy: ~15 ms; `xnav --help` imports this module

    from sim.cli.checks import FlagError

    if args.redesign and args.launch is not None:
        raise FlagError("--redesign: redoes the cached 2026 design; --launch DATE always designs "
                        "anew")
    if args.tof_days is not None and args.launch is None:
        raise FlagError("--tof-days: only with --launch DATE (the 2026 design's is its own)")
    if args.tof_days is not None and not 30.0 <= args.tof_days <= 1500.0:
        raise FlagError(f"--tof-days {args.tof_days:g}: expected 30 .. 1500 days")
    if args.step_s is not None and args.oem is None:
        raise FlagError("--step-s: only with --oem FILE.oem (the spacing of the OEM's states)")
    step_s = DEFAULT_STEP_S if args.step_s is None else args.step_s
    if not 60.0 <= step_s <= 86400.0:
        raise FlagError(f"--step-s {step_s:g}: expected 60 .. 86400 s")
    with warnings.catch_warnings(record=True) as caught:
        warnings.filterwarnings("always", message=".*dubious year")
        if args.launch is not None:
            cruise = _launch_cruise(args.launch, args.tof_days)
            title = f"Earth-to-Mars cruise (launch {args.launch})"
        else:
            if args.redesign:
                design.CACHE_PATH.unlink(missing_ok=True)
            cruise = design.default_cruise()
            title = "Earth-to-Mars cruise (2026 window, minimum C3)"
        out = cruise.summary()
        out["plot"] = plot_cruise(cruise, args.plot) if args.plot else None
        out["oem"], out["oem_flight_model"] = (_write_oem(cruise, args.oem, step_s)
                                               if args.oem else (None, None))
    for w in caught:
        if "dubious year" not in str(w.message):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if any("dubious year" in str(w.message) for w in caught):
        # ERFA's "dubious year": UTC past the leap-second table's last entry
        if _year(args.launch) is not None and _year(args.launch) < 1960:
            print("xnav trajectory: note: UTC dates before 1960 are before the leap-second table "
                  "(and UTC itself): ERFA extrapolates the earliest offset", file=sys.stderr)
        else:
            print("xnav trajectory: note: UTC dates beyond the leap-second table assume no new "
                  "leap second (ERFA)", file=sys.stderr)
    if args.json:
        print(json.dumps(out))
    else:
        print(title)
        print(f"  departure (Earth centre, UTC)  {out['departure_utc']}")
        print(f"  arrival (Mars centre, UTC)     {out['arrival_utc']}")
        print(f"  C3                             {out['c3_km2s2']:.3f} km^2/s^2")
        print(f"  arrival v-infinity             {out['vinf_arrival_kms']:.3f} km/s")
        print(f"  time of flight                 {out['tof_days']:.1f} days")
        print(f"  cruise (SOI exit to SOI entry) {out['cruise_start_utc']} .. {out['cruise_end_utc']}"
              f" ({out['cruise_days']:.1f} days)")
        print(f"  closest approach to Mars       {out['closest_approach_km']:.0f} km (truth dynamics)")
        print(f"  plot                           {out['plot'] or 'none (--plot FILE.png)'}")
        print(f"  OEM                            {out['oem'] or 'none (--oem FILE.oem)'}")
        fm = out["oem_flight_model"]
        if fm:
            print(f"  OEM force model                {fm['force_model']}: v0 corrected by "
                  f"{fm['correction_mps'] * 1e3:.1f} mm/s to the same SOI entry (uncorrected "
                  f"miss {fm['uncorrected_miss_km']:.0f} km); at most {fm['max_from_truth_km']:.1f}"
                  " km from the truth-dynamics design")
    return 0


def _launch_cruise(launch: str, tof_days):
    from sim.cli.checks import FlagError
    from sim.truth.cruise_design import TrajectoryDesignError
    from sim.truth.launch_design import design_for_launch

    from ephemeris.timescales import utc_to_mission

    try:
        t_launch = utc_to_mission(launch)
    except Exception:  # astropy raises several types (ValueError, TypeError, ...) on a bad date
        raise FlagError(f"--launch {launch!r}: not a UTC date (ISO 8601, e.g. 2028-11-01)") from None
    # the arrival, not the launch, is what leaves DE421 first: say so in the launch's terms
    from ephemeris.constants import DAY_S
    from ephemeris.planets import default_de421
    from sim.truth.cruise_design import TOF_DAYS
    de = default_de421()
    jd_launch = 2451545.0 + float(t_launch.to_seconds()) / DAY_S      # TDB s since J2000
    longest_days = float(tof_days) if tof_days is not None else TOF_DAYS[1]
    if not de.start_jd <= jd_launch <= de.end_jd - longest_days:
        raise FlagError(f"--launch {launch}: the cruise (launch + up to {longest_days:g} days of "
                        f"flight) would be outside DE421 (JD {de.start_jd:.1f}..{de.end_jd:.1f}); "
                        f"the latest launch is JD {de.end_jd - longest_days:.1f}")
    try:
        return design_for_launch(launch, tof_days)
    except TrajectoryDesignError as exc:
        raise FlagError(f"--launch {launch}: no cruise: {exc}") from None
    except ValueError as exc:          # astropy: not a date; DE421: outside 1900 .. 2050
        raise FlagError(f"--launch {launch}: {exc}") from None


def _write_oem(cruise, path, step_s: float):
    """(path, what the flight model changed): the cruise under the filter's force model."""
    from ephemeris.timescales import MissionTime
    from sim.formats.oem import write_oem_states
    from sim.truth.flight_model_cruise import flight_model_arc

    arc = flight_model_arc(cruise, step_s)
    write_oem_states(path, MissionTime.from_seconds(arc.t_s), arc.states,
                     object_name="XNAV CRUISE", object_id="XNAV-CRUISE")
    return str(path), arc.summary()
