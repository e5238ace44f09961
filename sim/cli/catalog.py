"""`xnav catalog [--json]`: the pulsar catalogue (the ten pulsars of the paper's Table 1)."""

from __future__ import annotations

import json

HELP = "list the pulsar catalogue (type, period, ecliptic position, X-ray flux, ...)"

COLUMNS = (
    # header, key, format
    ("name", "name", "{}"),
    ("type", "type", "{}"),
    ("period_s", "period_s", "{:.6f}"),
    ("ecl_lon_deg", "ecl_lon_deg", "{:.2f}"),
    ("ecl_lat_deg", "ecl_lat_deg", "{:.2f}"),
    ("unit_vector_icrf", "unit_vector_icrf", "[{:+.5f} {:+.5f} {:+.5f}]"),
    ("dist_kpc", "distance_kpc", "{:.3g}"),
    ("flux_ph_cm2_s", "flux_ph_cm2_s", "{:.3g}"),
    ("pulsed_frac", "pulsed_fraction", "{:.3g}"),
    ("duty", "duty_cycle", "{:.3g}"),
    ("pos_err_mas", "pos_err_mas", "{:.4g}"),
)


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON list of objects")


def format_table(records) -> str:
    rows = [[h for h, _, _ in COLUMNS]]
    for r in records:
        row = []
        for _, key, fmt in COLUMNS:
            value = r[key]
            row.append(fmt.format(*value) if isinstance(value, list) else fmt.format(value))
        rows.append(row)
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    lines = []
    for n, row in enumerate(rows):
        cells = [c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def run(args) -> int:
    # lazy: the catalogue module costs ~0.15 s (astropy) and `xnav --help` imports this module
    from ephemeris.pulsars import load_catalogue

    records = [p.summary() for p in load_catalogue().values()]
    if args.json:
        print(json.dumps(records, indent=2))
    else:
        print(format_table(records))
        print("\nEcliptic J2000 (IAU 1976 obliquity); flux: 2-10 keV photons, pulsed + unpulsed; "
              "sources and uncertain values: ephemeris/data/SOURCES.md")
    return 0
