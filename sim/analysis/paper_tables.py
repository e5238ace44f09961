"""The paper's Tables 1-5 as data: every published cell, transcribed from the paper.

Reference: Shemar et al., "Feasibility and performance assessment of a practical autonomous deep
space navigation system based on X-ray pulsar timing". A value in parentheses in the paper belongs
to the craft on the ecliptic y axis (velocity along y); the others to the x axis (velocity along
x). `sim.analysis.paper` computes the same cells with this software.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ephemeris.constants import AU_M
from sim.analysis.error_budget import BudgetInputError

# --- Table 1 ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Table1Row:
    kind: str
    period_s: float
    analytic_focusing_km: float
    analytic_collimated_km: float
    simulated_5e3_km: float | None
    simulated_5e4_km: float | None
    position_error_mas: float


TABLE1 = {
    "B1937+21": Table1Row("ms", 0.00155, 1.2, 16, 4.4, 1.2, 0.04),
    "B0531+21": Table1Row("fd", 0.03308, 1.5, 1.3, 2.5, 0.7, 3.43),
    "B1821-24": Table1Row("ms", 0.00305, 5.9, 110, 10.0, 2.8, 6.01),
    "J0218+4232": Table1Row("ms", 0.00232, 9.1, 100, None, None, 31.12),
    "J0205+6449": Table1Row("fd", 0.06568, 45, 110, None, None, 714.49),
    "J0437-4715": Table1Row("ms", 0.00575, 83, 670, 67, 16, 0.05),
    "B0540-69": Table1Row("fd", 0.05035, 96, 160, None, None, 69.07),
    "J1012+5307": Table1Row("ms", 0.00525, 110, 2800, 41, 23, 0.48),
    "J0030+0451": Table1Row("ms", 0.00486, 120, 1800, None, None, 21.35),
    "B1509-58": Table1Row("fd", 0.15065, 180, 290, None, None, 1216.4),
}
SIMULATED_PULSARS = tuple(name for name, row in TABLE1.items() if row.simulated_5e3_km is not None)
TOBS_S = (5e4, 5e3)

#: Astrometric errors (mas, per axis) used for the paper's budgets where Table 1 as printed is
#: inconsistent with the paper's own results (see the module docstring).
EFFECTIVE_POSITION_ERROR_MAS = {"B1821-24": 0.601}
#: The cell (both Tobs columns: the contribution does not depend on Tobs) it is calibrated on.
CALIBRATION_CELL = ("2", "B1937+21, B1821-24, J0437-4715", "pulsar_position", "position", "x=1 AU")


def is_calibration_cell(cell) -> bool:
    """True for the published cell(s) an input of ours was calibrated on."""
    return (cell.table, cell.set_name, cell.source, cell.quantity, cell.state) == CALIBRATION_CELL


def paper_instrument_sigma_m(name: str, tobs_s: float) -> float:
    """The paper's own simulated instrument range error (Table 1), for Tobs 5e3 or 5e4 s."""
    row = TABLE1.get(name)
    if row is None or row.simulated_5e3_km is None:
        raise BudgetInputError(f"the paper simulated no range error for {name} "
                               f"(it did for {', '.join(SIMULATED_PULSARS)})")
    if np.isclose(tobs_s, 5e3):
        return row.simulated_5e3_km * 1e3
    if np.isclose(tobs_s, 5e4):
        return row.simulated_5e4_km * 1e3
    raise BudgetInputError(f"the paper simulated Tobs = 5e3 and 5e4 s only, not {tobs_s:g} s")


# --- craft states and pulsar sets ---------------------------------------------------------------

V_KMS = 30.0
STATES = {
    "x=30 AU": (np.array([30.0, 0, 0]) * AU_M, np.array([V_KMS, 0, 0]) * 1e3),
    "y=30 AU": (np.array([0, 30.0, 0]) * AU_M, np.array([0, V_KMS, 0]) * 1e3),
    "x=1 AU": (np.array([1.0, 0, 0]) * AU_M, np.array([V_KMS, 0, 0]) * 1e3),
    "y=1 AU": (np.array([0, 1.0, 0]) * AU_M, np.array([0, V_KMS, 0]) * 1e3),
}
SETS = {
    "B1937+21": ("B1937+21",),
    "B0531+21": ("B0531+21",),
    "B1937+21, B1821-24, J0437-4715": ("B1937+21", "B1821-24", "J0437-4715"),
    "B1937+21, B0531+21, J0437-4715": ("B1937+21", "B0531+21", "J0437-4715"),
    "B1937+21, B1821-24, J1012+5307, J0437-4715": ("B1937+21", "B1821-24", "J1012+5307",
                                                   "J0437-4715"),
}
_SET_I, _SET_III, _SET_IV = list(SETS)[2:]

QUANTITY_UNITS = {"position": "km", "velocity": "m/s", "clock offset": "s", "clock drift": "s/s",
                  "PDOP": "", "GDOP": ""}
SOURCE_LABELS = {"instrument_and_timing_model": "instrument and timing model",
                 "pulsar_position": "pulsar position", "total": "total"}


@dataclass(frozen=True)
class PaperCell:
    """One published number and how to compute ours.

    ``set_name`` keys ``SETS``; ``source`` keys ``sim.analysis.error_budget.SOURCES``; ``quantity`` keys
    ``QUANTITY_UNITS``; ``state`` keys ``STATES`` (None for DOP and Table 1 cells).
    """

    table: str
    row: str
    column: str
    unit: str
    paper: float
    set_name: str | None = None
    source: str | None = None
    quantity: str | None = None
    tobs_s: float | None = None
    state: str | None = None


def _tobs_label(tobs_s: float) -> str:
    return "Tobs=5e4 s" if tobs_s == 5e4 else "Tobs=5e3 s"


def _budget_cell(table, set_name, source, quantity, tobs_s, state, paper, row_label=None):
    row = row_label or f"{set_name} | {SOURCE_LABELS[source]}"
    return PaperCell(table, row, f"{quantity}, {_tobs_label(tobs_s)}, {state}",
                     QUANTITY_UNITS[quantity], paper, set_name, source, quantity, tobs_s, state)


def _pairs(table, set_name, source, quantity, states, values_5e4, values_5e3, row_label=None):
    """Cells for (x value, y value) pairs at Tobs 5e4 and 5e3 s; a None y value is not published."""
    cells = []
    for tobs_s, values in ((5e4, values_5e4), (5e3, values_5e3)):
        for state, value in zip(states, values):
            if value is not None:
                cells.append(_budget_cell(table, set_name, source, quantity, tobs_s, state, value,
                                          row_label))
    return cells


def _table1_cells() -> list[PaperCell]:
    cells = []
    for name, row in TABLE1.items():
        cells.append(PaperCell("1", name, "pulsar period", "s", row.period_s))
        cells.append(PaperCell("1", name, "range error analytical focusing, Tobs=5e3 s", "km",
                               row.analytic_focusing_km))
        cells.append(PaperCell("1", name, "range error analytical collimated, Tobs=5e3 s", "km",
                               row.analytic_collimated_km))
        if row.simulated_5e3_km is not None:
            cells.append(PaperCell("1", name, "range error simulated focusing, Tobs=5e3 s", "km",
                                   row.simulated_5e3_km))
            cells.append(PaperCell("1", name, "range error simulated focusing, Tobs=5e4 s", "km",
                                   row.simulated_5e4_km))
        cells.append(PaperCell("1", name, "position error", "mas", row.position_error_mas))
    return cells


def _table2_cells() -> list[PaperCell]:
    x1y1 = ("x=1 AU", "y=1 AU")
    itm, pp, tot = "instrument_and_timing_model", "pulsar_position", "total"
    c = []
    for set_name, (itm_p, itm_v, pp_p, pp_v, tot_p5, tot_p3, tot_v5, tot_v3) in {
        "B1937+21": ((1.4, 4.6), (0.03, 1), (0.02, 0.02), (5e-6, 5e-6),
                     (1.4, 1.4), (4.6, 4.6), (0.03, 0.03), (1, 1)),
        "B0531+21": ((3.7, 5.5), (0.07, 1), (2, 0.2), (500e-6, 50e-6),
                     (4.5, 3.7), (6, 5.5), (0.07, 0.07), (1, 1)),
        _SET_I: ((30, 120), (0.6, 25), (0.6, 0.3), (0.1e-3, 0.05e-3),
                 (30, 30), (120, 120), (0.6, 0.6), (25, 25)),
        _SET_III: ((30, 110), (0.6, 20), (3, 0.3), (0.7e-3, 0.07e-3),
                   (30, 30), (110, 110), (0.6, 0.6), (20, 20)),
    }.items():
        # The instrument-and-timing-model row has one value per Tobs: it does not depend on state.
        c += _pairs("2", set_name, itm, "position", x1y1, (itm_p[0], None), (itm_p[1], None))
        c += _pairs("2", set_name, itm, "velocity", x1y1, (itm_v[0], None), (itm_v[1], None))
        c += _pairs("2", set_name, pp, "position", x1y1, pp_p, pp_p)
        c += _pairs("2", set_name, pp, "velocity", x1y1, pp_v, pp_v)
        c += _pairs("2", set_name, tot, "position", x1y1, tot_p5, tot_p3)
        c += _pairs("2", set_name, tot, "velocity", x1y1, tot_v5, tot_v3)
    return c


def _table3_cells() -> list[PaperCell]:
    x1y1 = ("x=1 AU", "y=1 AU")
    s = _SET_IV
    c = []
    for source, quantity, v5, v3 in (
        ("instrument_and_timing_model", "position", (30, None), (80, None)),
        ("instrument_and_timing_model", "clock offset", (40e-6, None), (100e-6, None)),
        ("instrument_and_timing_model", "velocity", (0.6, None), (15, None)),
        ("instrument_and_timing_model", "clock drift", (1e-9, None), (20e-9, None)),
        ("pulsar_position", "position", (0.7, 0.5), (0.7, 0.5)),
        ("pulsar_position", "clock offset", (0.3e-6, 0.2e-6), (0.3e-6, 0.2e-6)),
        ("pulsar_position", "velocity", (0.2e-3, 0.1e-3), (0.2e-3, 0.1e-3)),
        ("pulsar_position", "clock drift", (1e-13, 0.5e-13), (1e-13, 0.5e-13)),
        ("total", "position", (30, 30), (80, 80)),
        ("total", "clock offset", (40e-6, 40e-6), (100e-6, 100e-6)),
        ("total", "velocity", (0.6, 0.6), (15, 15)),
        ("total", "clock drift", (1e-9, 1e-9), (20e-9, 20e-9)),
    ):
        c += _pairs("3", s, source, quantity, x1y1, v5, v3)
    return c


def _summary_cells(table, set_name, label, quantity, v30_5e4, v30_5e3, v1_5e4, v1_5e3):
    row = f"{label} {set_name}"
    return (_pairs(table, set_name, "total", quantity, ("x=30 AU", "y=30 AU"), v30_5e4, v30_5e3,
                   row)
            + _pairs(table, set_name, "total", quantity, ("x=1 AU", "y=1 AU"), v1_5e4, v1_5e3, row))


def _table4_cells() -> list[PaperCell]:
    i, iii = "(i) absolute, 3 pulsars:", "(iii) absolute, 3 pulsars:"
    iv = "(iv) absolute, 4 pulsars:"
    c = [PaperCell("4", f"{i} {_SET_I}", "PDOP", "", 2.9, _SET_I, quantity="PDOP"),
         PaperCell("4", f"{iii} {_SET_III}", "PDOP", "", 2.6, _SET_III, quantity="PDOP"),
         PaperCell("4", f"{iv} {_SET_IV}", "GDOP", "", 2.6, _SET_IV, quantity="GDOP")]
    c += _summary_cells("4", _SET_I, i, "position", (35, 30), (120, 120), (30, 30), (120, 120))
    c += _summary_cells("4", _SET_I, i, "velocity", (0.6, 0.6), (25, 25), (0.6, 0.6), (25, 25))
    c += _summary_cells("4", _SET_III, iii, "position", (100, 30), (140, 110), (30, 30), (110, 110))
    c += _summary_cells("4", _SET_III, iii, "velocity", (0.6, 0.6), (20, 20), (0.6, 0.6), (20, 20))
    c += _summary_cells("4", _SET_IV, iv, "position", (35, 35), (80, 80), (30, 30), (80, 80))
    c += _summary_cells("4", _SET_IV, iv, "clock offset", (40e-6, 40e-6), (100e-6, 100e-6),
                        (40e-6, 40e-6), (100e-6, 100e-6))
    c += _summary_cells("4", _SET_IV, iv, "velocity", (0.6, 0.6), (15, 15), (0.6, 0.6), (15, 15))
    c += _summary_cells("4", _SET_IV, iv, "clock drift", (1e-9, 1e-9), (20e-9, 20e-9),
                        (1e-9, 1e-9), (20e-9, 20e-9))
    return c


def _table5_cells() -> list[PaperCell]:
    v, vi = "(v) delta correction:", "(vi) delta correction:"
    return (_summary_cells("5", "B1937+21", v, "position", (1.6, 1.5), (4.7, 4.7), (1.4, 1.4),
                           (4.6, 4.6))
            + _summary_cells("5", "B1937+21", v, "velocity", (0.03, 0.03), (1, 1), (0.03, 0.03),
                             (1, 1))
            + _summary_cells("5", "B0531+21", vi, "position", (70, 10), (70, 10), (4.5, 3.7),
                             (6, 5.5))
            + _summary_cells("5", "B0531+21", vi, "velocity", (0.07, 0.07), (1, 1), (0.07, 0.07),
                             (1, 1)))


def paper_cells() -> list[PaperCell]:
    """Every published cell of Tables 1-5."""
    return _table1_cells() + _table2_cells() + _table3_cells() + _table4_cells() + _table5_cells()

