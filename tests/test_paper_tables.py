"""The paper's Tables 2-5 recomputed through Equation 2 and compared with the published cells.

The comparison is computed here from ``sim.analysis.paper.compute_cells``; the published numbers are the
transcription in ``sim.analysis.paper``. Inputs: the paper's own Table 1 range errors (``instrument=
'paper'``, so the test checks the propagation, geometry and astrometric terms), and, when the
photons-to-TOA simulator exists, our simulated range errors end to end.
"""

import numpy as np
import pytest

from sim.analysis.paper import compute_cells
from sim.analysis.paper_tables import CALIBRATION_CELL, TABLE1, is_calibration_cell, paper_cells

CANNOT_MATCH = "cannot match"


@pytest.fixture(scope="module")
def cells_paper_inputs():
    return compute_cells(instrument="paper", trials=20_000, seed=1, simulate_table1=False)


def _check(cells):
    failures = []
    for c in cells:
        t = c.cell.table
        if t == "1":
            continue
        if c.cell.quantity in ("PDOP", "GDOP"):
            if abs(c.ours - c.cell.paper) >= 0.05:
                failures.append(c)
        elif t in ("4", "5") and c.cell.quantity == "position":
            if not 0.65 <= c.ratio <= 1.35:
                failures.append(c)
        elif t in ("2", "3"):
            if not 0.5 <= c.ratio <= 2.0:
                failures.append(c)
    return failures


def test_every_published_cell_is_transcribed():
    cells = paper_cells()
    per_table = {t: sum(c.table == t for c in cells) for t in "12345"}
    # Table 1: 10 pulsars x (period, 2 analytic, position error) + 5 x 2 simulated.
    assert per_table == {"1": 50, "2": 80, "3": 40, "4": 67, "5": 32}
    assert len({(c.table, c.row, c.column) for c in cells}) == len(cells)
    assert TABLE1["J0437-4715"].simulated_5e4_km == 16 and TABLE1["B1509-58"].period_s == 0.15065


def test_dop_cells_within_0p05(cells_paper_inputs):
    dops = [c for c in cells_paper_inputs if c.cell.quantity in ("PDOP", "GDOP")]
    assert len(dops) == 3
    for c in dops:
        assert abs(c.ours - c.cell.paper) < 0.05, c.as_dict()


def test_tables_2_to_5_within_tolerance_with_the_papers_inputs(cells_paper_inputs):
    """Tables 4-5 total positions within +-35%, Tables 2-3 contributions within a factor 2; the
    only exceptions are the cells whose note explains why they cannot match."""
    failures = _check(cells_paper_inputs)
    unexplained = [c.as_dict() for c in failures if CANNOT_MATCH not in (c.note or "")]
    assert not unexplained
    # The explained exceptions are the four y=1 AU pulsar-position cells of the B1821-24 set.
    assert len(failures) == 4
    assert all(c.cell.table == "2" and c.cell.state == "y=1 AU" and "B1821-24" in c.cell.row
               for c in failures)


def test_velocity_and_clock_cells_within_factor_2_in_tables_4_and_5(cells_paper_inputs):
    for c in cells_paper_inputs:
        if c.cell.table in ("4", "5") and c.cell.quantity not in ("position", "PDOP", "GDOP"):
            assert 0.5 <= c.ratio <= 2.0, c.as_dict()


def test_b1821_astrometry_as_printed_contradicts_the_papers_budgets():
    """Table 1's 6.01 mas gives ten times the paper's own Table 2 and Table 4 figures; this is
    why EFFECTIVE_POSITION_ERROR_MAS exists. The calibration cell is only Table 2's x = 1 AU one;
    Table 3's and Table 4's 30 AU cells test the calibrated value (previous test)."""
    cells = compute_cells(instrument="paper", trials=5_000, seed=2, published_position_errors=True,
                          simulate_table1=False)
    calib = [c for c in cells if is_calibration_cell(c.cell)]
    assert len(calib) == 2 and all(8 < c.ratio < 12 for c in calib)
    t4 = [c for c in cells if c.cell.table == "4" and c.cell.quantity == "position"
          and c.cell.state == "x=30 AU" and "B1821-24" in c.cell.row]
    assert len(t4) == 4 and all(c.ratio > 1.5 for c in t4)      # outside the +-35% band
    assert CALIBRATION_CELL[0] == "2"


def test_json_cells_have_the_contract_keys(cells_paper_inputs):
    for c in cells_paper_inputs[:60] + cells_paper_inputs[-40:]:
        d = c.as_dict()
        assert {"table", "row", "column", "unit", "paper", "ours", "ratio"} <= set(d)
        if d["ours"] is not None and d["paper"]:
            assert d["ratio"] == pytest.approx(d["ours"] / d["paper"])


@pytest.mark.slow
def test_tables_2_to_5_with_our_simulated_toa_errors():
    """End to end with our simulated TOA errors. The propagation is tested above; here every cell
    outside the tolerance must carry a note saying why (its instrument input differs from the
    paper's Table 1 input, or the cell cannot match at all), and the single-pulsar totals must be
    the quadrature sum of the simulated instrument error, the timing model and the direction
    term."""
    pytest.importorskip("sim.analysis.toa_statistics")
    from ephemeris.constants import C_MPS
    from ephemeris.pulsars import load_catalogue, timing_model_error_s
    from sim.analysis.error_budget import UPDATE_WINDOW_S
    from sim.analysis.paper import SimulatedInstrument

    cells = compute_cells(instrument="simulated", trials=20_000, seed=3, toa_trials=100,
                          simulate_table1=False)
    assert all(c.ours is not None for c in cells if c.cell.table != "1")
    for c in _check(cells):
        note = c.note or ""
        assert CANNOT_MATCH in note or "differs from the paper's Table 1 input" in note, c.as_dict()

    cat = load_catalogue()
    source = SimulatedInstrument(trials=100, seed=3, catalogue=cat)
    for c in cells:
        if (c.cell.table == "2" and c.cell.set_name == "B1937+21" and c.cell.source == "total"
                and c.cell.quantity == "position"):
            tm = C_MPS * timing_model_error_s(cat["B1937+21"], UPDATE_WINDOW_S["ms"])
            expected = np.hypot(source("B1937+21", c.cell.tobs_s), tm) / 1e3
            assert c.ours == pytest.approx(expected, rel=0.03)       # direction term: 0.03 km


@pytest.mark.slow
def test_cli_paper_json_lists_every_cell(capsys):
    import json

    from sim.cli import main

    assert main(["paper", "--json", "--instrument", "paper", "--trials", "2000"]) == 0
    cells = json.loads(capsys.readouterr().out)
    assert len(cells) == len(paper_cells())
    dops = {c["column"]: c for c in cells if c["table"] == "4" and c["column"] in ("PDOP", "GDOP")}
    assert set(dops) == {"PDOP", "GDOP"}
    for c in cells:
        assert {"table", "row", "column", "unit", "paper", "ours", "ratio"} <= set(c)


def test_paper_instrument_sigma_refuses_unsimulated_cases_with_a_budget_error():
    """The paper simulated five pulsars at Tobs 5e3 and 5e4 s only; anything else is an input
    error (BudgetInputError, one line through the CLI), not a NameError."""
    from sim.analysis.error_budget import BudgetInputError
    from sim.analysis.paper_tables import SIMULATED_PULSARS, paper_instrument_sigma_m

    unsimulated = next(name for name in TABLE1 if name not in SIMULATED_PULSARS)
    with pytest.raises(BudgetInputError, match="simulated no range error"):
        paper_instrument_sigma_m(unsimulated, 5e3)
    with pytest.raises(BudgetInputError, match="5e3 and 5e4 s only"):
        paper_instrument_sigma_m(SIMULATED_PULSARS[0], 1e4)
    assert paper_instrument_sigma_m(SIMULATED_PULSARS[0], 5e3) > 0
