"""The paper's Tables 1-5 computed by this software (the published cells: `sim.analysis.paper_tables`).

Our values come from:
- Table 1: the catalogue (period, astrometric error), ``sim.analysis.range_error`` (analytic range
  errors) and ``sim.analysis.toa_statistics.simulate_toa`` (simulated focusing-instrument range errors).
- Tables 2-5: ``sim.analysis.error_budget.propagate`` (the paper's Equation 2 as a Monte Carlo) with the
  instrument range errors from one of three sources (``INSTRUMENT_SOURCES``), the timing-model
  error from ``ephemeris.pulsars.timing_model_error_s`` over the paper's update windows, and the
  astrometric errors of Table 1.
- Table 4's DOPs: ``sim.analysis.dop`` with ecliptic J2000 unit vectors from the catalogue.

One input is not taken as published: B1821-24's astrometric error. Table 1 lists 6.01 mas, but the
paper's own budgets imply about a tenth of that: Table 2's pulsar-position contribution for the set
B1937+21, B1821-24, J0437-4715 at x = 1 AU is 0.6 km, while 6.01 mas gives 6.2 km. We calibrate on
that one cell (0.601 mas gives 0.62 km, consistent with a decimal slip in Table 1) and test the
value on the others (Table 3's 0.7 km, Table 4's 30 AU totals). ``EFFECTIVE_POSITION_ERROR_MAS``
holds it; ``compute_cells(..., published_position_errors=True)`` uses Table 1 as printed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ephemeris.constants import C_MPS
from ephemeris.pulsars import load_catalogue, timing_model_error_s
from sim.analysis.dop import dilution_of_precision
from sim.analysis.error_budget import (UPDATE_WINDOW_S, Budget, BudgetInputError, catalogue_terms,
                                       ecliptic_unit_vector, propagate, resolve_pulsars)
from sim.analysis.paper_tables import (EFFECTIVE_POSITION_ERROR_MAS, SETS, SIMULATED_PULSARS,
                                       STATES, TABLE1, TOBS_S, PaperCell, is_calibration_cell,
                                       paper_cells, paper_instrument_sigma_m)
from sim.analysis.toa_statistics import analytic_range_error_km, simulate_toa


# --- our values -------------------------------------------------------------------------------

INSTRUMENT_SOURCES = ("simulated", "paper", "analytic")


def analytic_instrument_sigma_m(name: str, tobs_s: float, instrument: str = "focusing",
                                catalogue: Mapping | None = None) -> float:
    """Analytic range error (docs/physics.md section 4, ``sim.analysis.range_error``) in metres.

    The instrument's background and effective area live with the photons-to-TOA simulator, so
    the value is taken from it: ``sim.analysis.toa_statistics.analytic_range_error_km``.
    """
    pulsar = resolve_pulsars([name], catalogue)[0]
    return float(analytic_range_error_km(pulsar, float(tobs_s), instrument)) * 1e3


class SimulatedInstrument:
    """Instrument range errors from ``sim.analysis.toa_statistics.simulate_toa`` (cached), with the analytic
    formula for pulsars the paper did not simulate (as the paper did), and for simulated ones
    whose pulse the flight TOA code detected in fewer than ``min_detection_rate`` of the trials
    (a range error over a few accepted dwells is no 1-sigma). ``labels`` records which source
    each (pulsar, Tobs) used; ``results`` keeps the raw ``simulate_toa`` records."""

    def __init__(self, trials: int = 100, seed: int = 0, mode: str = "binned",
                 simulated_pulsars=SIMULATED_PULSARS, catalogue: Mapping | None = None,
                 min_detection_rate: float = 0.5):
        self.trials, self.seed, self.mode = trials, seed, mode
        self.simulated_pulsars = tuple(simulated_pulsars)
        self.catalogue = catalogue
        self.min_detection_rate = float(min_detection_rate)
        self.labels: dict[tuple[str, float], str] = {}
        self.results: dict[tuple[str, float], dict] = {}
        self._cache: dict[tuple[str, float], float] = {}

    def simulate(self, name: str, tobs_s: float) -> dict:
        """The raw ``simulate_toa`` record for (name, Tobs), cached."""
        key = (name, float(tobs_s))
        if key not in self.results:
            self.results[key] = simulate_toa(name, float(tobs_s), self.trials,
                                             instrument="focusing", seed=self.seed,
                                             mode=self.mode)
        return self.results[key]

    def __call__(self, name: str, tobs_s: float) -> float:
        key = (name, float(tobs_s))
        if key not in self._cache:
            if name in self.simulated_pulsars:
                out = self.simulate(name, tobs_s)
                rate = float(out.get("detection_rate", 1.0))
                simulated = out.get("range_error_km_simulated")
                if simulated is not None and rate >= self.min_detection_rate:
                    self._cache[key] = float(simulated) * 1e3
                    self.labels[key] = f"simulate_toa ({self.mode}, {self.trials} trials)"
                else:
                    self._cache[key] = analytic_instrument_sigma_m(name, tobs_s,
                                                                   catalogue=self.catalogue)
                    self.labels[key] = (f"analytic formula (simulate_toa detected the pulse in "
                                        f"{rate:.0%} of {self.trials} trials)")
            else:
                self._cache[key] = analytic_instrument_sigma_m(name, tobs_s,
                                                               catalogue=self.catalogue)
                self.labels[key] = "analytic formula (the paper simulated only five pulsars)"
        return self._cache[key]


def _range_error_m_from_toa(out: Mapping) -> float:
    """The simulated 1-sigma range error (m) from a ``simulate_toa`` result."""
    for key in ("range_error_km_simulated", "range_error_sim_km", "range_error_km"):
        if key in out and out[key] is not None:
            return float(out[key]) * 1e3
    for key in ("sigma_toa_sim_s", "sigma_toa_s"):
        if key in out and out[key] is not None:
            return float(out[key]) * C_MPS
    raise KeyError(f"simulate_toa result has no range-error key (keys: {', '.join(out)})")


def instrument_source(kind: str, *, trials: int = 100, seed: int = 0,
                      catalogue: Mapping | None = None) -> Callable[[str, float], float]:
    """The instrument range-error callable for ``kind`` in ``INSTRUMENT_SOURCES``."""
    if kind == "simulated":
        return SimulatedInstrument(trials=trials, seed=seed, catalogue=catalogue)
    if kind == "paper":
        return paper_instrument_sigma_m
    if kind == "analytic":
        return lambda name, tobs_s: analytic_instrument_sigma_m(name, tobs_s, catalogue=catalogue)
    raise BudgetInputError(f"unknown instrument source {kind!r}; choose one of "
                           f"{', '.join(INSTRUMENT_SOURCES)}")


@dataclass
class ComputedCell:
    cell: PaperCell
    ours: float | None
    note: str | None = None

    @property
    def ratio(self) -> float | None:
        if self.ours is None or self.cell.paper == 0:
            return None
        return self.ours / self.cell.paper

    def as_dict(self) -> dict:
        d = {"table": self.cell.table, "row": self.cell.row, "column": self.cell.column,
             "unit": self.cell.unit, "paper": self.cell.paper, "ours": self.ours,
             "ratio": self.ratio}
        if self.note:
            d["note"] = self.note
        return d


def _extract(budget: Budget, source: str, quantity: str) -> float | None:
    c = budget.contributions[source]
    if quantity == "position":
        return c.position_m / 1e3
    if quantity == "velocity":
        return c.velocity_mps
    if quantity == "clock offset":
        return c.clock_offset_s
    if quantity == "clock drift":
        return c.clock_drift
    raise ValueError(f"unknown quantity {quantity!r}")


def compute_budgets(instrument: Callable[[str, float], float], *, trials: int = 20_000,
                    seed: int = 0, published_position_errors: bool = False,
                    timing_model=None, catalogue: Mapping | None = None) -> dict:
    """Budgets for every (set, Tobs, state) the paper reports: key (set_name, tobs_s, state)."""
    pos_err = {} if published_position_errors else dict(EFFECTIVE_POSITION_ERROR_MAS)
    for name, row in TABLE1.items():
        pos_err.setdefault(name, row.position_error_mas)
    rng = np.random.default_rng(seed)
    budgets = {}
    for set_name, names in SETS.items():
        for tobs_s in TOBS_S:
            terms = catalogue_terms(names, tobs_s, instrument, position_error_mas=pos_err,
                                    timing_model=timing_model, catalogue=catalogue)
            for state, (r, v) in STATES.items():
                budgets[(set_name, tobs_s, state)] = propagate(terms, tobs_s, r, v, trials=trials,
                                                               rng=rng)
    return budgets


def compute_cells(*, instrument: str = "simulated", trials: int = 20_000, seed: int = 0,
                  toa_trials: int = 100, published_position_errors: bool = False,
                  simulate_table1: bool = True,
                  timing_model=None, catalogue: Mapping | None = None) -> list[ComputedCell]:
    """Our value for every published cell, with notes where our physics differs."""
    catalogue = load_catalogue() if catalogue is None else catalogue
    simulator = None
    if simulate_table1 or instrument == "simulated":
        simulator = SimulatedInstrument(trials=toa_trials, seed=seed, catalogue=catalogue)
    source = (simulator if instrument == "simulated" and simulator is not None
              else instrument_source(instrument, trials=toa_trials, seed=seed, catalogue=catalogue))
    budgets = compute_budgets(source, trials=trials, seed=seed,
                              published_position_errors=published_position_errors,
                              timing_model=timing_model, catalogue=catalogue)
    notes = _Notes(instrument, source, published_position_errors, catalogue)
    out = []
    for cell in paper_cells():
        if cell.table == "1":
            out.append(_table1_value(cell, catalogue, simulator))
            continue
        if cell.quantity in ("PDOP", "GDOP"):
            n = np.array([ecliptic_unit_vector(catalogue[p]) for p in SETS[cell.set_name]])
            dop = dilution_of_precision(n, cell.quantity == "GDOP")
            ours = dop.pdop if cell.quantity == "PDOP" else dop.gdop
            out.append(ComputedCell(cell, float(ours),
                                    "ecliptic J2000 unit vectors from the catalogue (ATNF)"))
            continue
        budget = budgets[(cell.set_name, cell.tobs_s, cell.state)]
        out.append(ComputedCell(cell, _extract(budget, cell.source, cell.quantity),
                                notes.for_cell(cell, budget)))
    return out


#: Ratio beyond which an instrument input of ours counts as different from the paper's.
INPUT_TOLERANCE = 1.35


class _Notes:
    """Notes wherever our inputs or physics differ from the paper's, and why."""

    def __init__(self, instrument, source, published_position_errors, catalogue):
        self.instrument = instrument
        self.source = source
        self.published = published_position_errors
        self.catalogue = catalogue

    def for_cell(self, cell: PaperCell, budget: Budget) -> str | None:
        names = SETS[cell.set_name]
        parts = []
        if cell.source in ("instrument_and_timing_model", "total"):
            if self.instrument == "simulated":
                labels = getattr(self.source, "labels", {})
                fallbacks = sorted({f"{n}: {labels[(n, cell.tobs_s)]}" for n in names
                                    if not labels.get((n, cell.tobs_s), "simulate_toa")
                                    .startswith("simulate_toa")})
                parts.append("instrument range errors from our simulate_toa, not the paper's "
                             "Table 1 values" + (f" (except {'; '.join(fallbacks)})"
                                                 if fallbacks else ""))
            elif self.instrument == "paper":
                parts.append("instrument range errors: the paper's own Table 1 simulated values")
            if self.instrument != "paper":
                off = []
                for n in names:
                    ours_km = self.source(n, cell.tobs_s) / 1e3
                    paper_km = paper_instrument_sigma_m(n, cell.tobs_s) / 1e3
                    if not 1 / INPUT_TOLERANCE <= ours_km / paper_km <= INPUT_TOLERANCE:
                        off.append(f"{n} {ours_km:.2g} km vs the paper's {paper_km:.2g} km")
                if off:
                    parts.append("our instrument range error differs from the paper's Table 1 "
                                 "input (" + "; ".join(off) + ") and carries into this cell")
            elif self.instrument == "analytic":
                parts.append("instrument range errors from the analytic formula")
        if cell.source in ("pulsar_position", "total") and "B1821-24" in names:
            if is_calibration_cell(cell):
                parts.append("calibration cell: B1821-24 astrometric error set to 0.601 mas "
                             "here (Table 1 prints 6.01 mas, which gives 6.2 km)")
            elif not self.published:
                parts.append("B1821-24 astrometric error 0.601 mas (calibrated on Table 2; "
                             "Table 1's 6.01 mas is inconsistent with the paper's budgets)")
                if cell.source == "pulsar_position" and cell.state == "y=1 AU":
                    parts.append("no single isotropic B1821-24 error gives both the paper's x "
                                 "and y values (Table 2: 0.6 and 0.3 km; 6.01 mas gives 6.2 and "
                                 "0.62 km, 0.601 mas 0.62 and 0.094 km), so this cell cannot "
                                 "match with the x one")
            else:
                parts.append("B1821-24 astrometric error 6.01 mas as printed in Table 1; the "
                             "paper's budgets imply ~0.6 mas")
        if cell.quantity in ("velocity", "clock drift") and cell.source != "pulsar_position":
            parts.append("range-rate error = range error / Tobs, as the paper derives it "
                         "(a constant timing-model offset enters too)")
        if "B0531+21" in names and cell.source in ("instrument_and_timing_model", "total"):
            crab = self.catalogue["B0531+21"]
            km = C_MPS * float(timing_model_error_s(crab, UPDATE_WINDOW_S["fd"])) / 1e3
            parts.append(f"Crab timing-model error over 3 days from timing_model_error_s: "
                         f"{km:.2g} km")
            # What the paper's single-Crab row implies at this Tobs (its Table 2 minus Table 1).
            implied = {t: float(np.sqrt(itm ** 2 - (paper_instrument_sigma_m("B0531+21", t)
                                                    / 1e3) ** 2))
                       for t, itm in ((5e4, 3.7), (5e3, 5.5))}
            here, other = implied[cell.tobs_s], implied[5e3 if cell.tobs_s == 5e4 else 5e4]
            if not 1 / INPUT_TOLERANCE <= km / here <= INPUT_TOLERANCE:
                parts.append(f"the paper's Table 2 minus Table 1 implies {here:.2g} km at this "
                             f"Tobs ({other:.2g} km at the other: its 100-trial scatter), so our "
                             f"Crab timing-model input differs from the paper's Table 1 input and "
                             f"carries into this cell")
        return "; ".join(parts) or None


def _table1_value(cell: PaperCell, catalogue: Mapping, simulator) -> ComputedCell:
    name = cell.row
    pulsar = catalogue[name]
    col = cell.column
    if col == "pulsar period":
        return ComputedCell(cell, float(pulsar.period_s),
                            "catalogue spin period (ATNF F0 at its epoch)")
    if col == "position error":
        note = "catalogue astrometric error"
        if name in EFFECTIVE_POSITION_ERROR_MAS:
            note += (f"; Tables 2-5 use {EFFECTIVE_POSITION_ERROR_MAS[name]} mas, the value the "
                     f"paper's own budgets imply (see Table 2)")
        return ComputedCell(cell, float(pulsar.pos_err_mas), note)
    if col.startswith("range error analytical"):
        kind = "focusing" if "focusing" in col else "collimated"
        try:
            value = analytic_instrument_sigma_m(name, 5e3, kind, catalogue) / 1e3
        except ImportError as exc:
            return ComputedCell(cell, None, f"analytic range error not available: {exc}")
        note = ("analytic formula (Ray et al. 2008) with the TOA simulator's instrument model "
                "and inputs")
        if kind == "focusing":
            note += ("; its effective fluxes are inferred from this column (sim/data/"
                     "xray_inputs.toml), so this column is not an independent test")
        return ComputedCell(cell, value, note)
    if col.startswith("range error simulated"):
        tobs_s = 5e3 if "5e3" in col else 5e4
        if simulator is None:
            return ComputedCell(cell, None, "simulate_toa not available or not asked for")
        out = simulator.simulate(name, tobs_s)
        value = out.get("range_error_km_simulated")
        return ComputedCell(cell, None if value is None else float(value),
                            f"simulate_toa ({simulator.mode}, {simulator.trials} trials; pulse "
                            f"detected in {out.get('detection_rate', float('nan')):.0%})")
    raise ValueError(f"unknown Table 1 column {col!r}")
