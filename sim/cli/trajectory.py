"""`xnav trajectory`: the default Earth-to-Mars cruise (2026 minimum-C3 transfer)."""

from __future__ import annotations

import json

from ephemeris.constants import AU_M, DAY_S

HELP = "the Earth-to-Mars cruise: dates, C3, v-infinity, closest approach, and a plot"


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", "--out", dest="plot", metavar="FILE.png", default=None,
                        help="write the cruise plot to this PNG (none unless asked)")
    parser.add_argument("--redesign", action="store_true",
                        help="redo the design (porkchop, Lambert, truth correction) and rewrite the cache")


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

    if args.redesign:
        design.CACHE_PATH.unlink(missing_ok=True)
    cruise = design.default_cruise()
    out = cruise.summary()
    out["plot"] = plot_cruise(cruise, args.plot) if args.plot else None
    if args.json:
        print(json.dumps(out))
    else:
        print("Earth-to-Mars cruise (2026 window, minimum C3)")
        print(f"  departure (Earth centre, UTC)  {out['departure_utc']}")
        print(f"  arrival (Mars centre, UTC)     {out['arrival_utc']}")
        print(f"  C3                             {out['c3_km2s2']:.3f} km^2/s^2")
        print(f"  arrival v-infinity             {out['vinf_arrival_kms']:.3f} km/s")
        print(f"  time of flight                 {out['tof_days']:.1f} days")
        print(f"  cruise (SOI exit to SOI entry) {out['cruise_start_utc']} .. {out['cruise_end_utc']}"
              f" ({out['cruise_days']:.1f} days)")
        print(f"  closest approach to Mars       {out['closest_approach_km']:.0f} km (truth dynamics)")
        print(f"  plot                           {out['plot'] or 'none (--plot FILE.png)'}")
    return 0
