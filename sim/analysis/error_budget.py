"""The paper's error propagation (its Equation 2) as a Monte Carlo, with per-source budgets.

Model
-----
Snapshot absolute navigation (Equation 1) solves ``H x = rho`` with one range per pulsar,
``rho_i = c P_i phi_i / 2 pi``. With a good clock (three pulsars) the rows of ``H`` are ``n_i'``
and ``x = r``; with the clock offset estimated (four pulsars) the rows are ``[n_i', 1]`` and
``x = [r; -c t]``. Perturbing Equation 1 gives Equation 2::

    delta x = H^-1 delta rho  -  H^-1 dN r

- ``delta rho_i``: the range error of pulsar i, the instrument's TOA error times c plus the
  timing-model prediction error after the update window (3 months for millisecond pulsars, 3 days
  for the Crab and the other young pulsars), each Gaussian with its 1-sigma.
- ``dN``: the rows are the unit-vector errors ``dn_i``, perpendicular to ``n_i``, made of two
  independent Gaussian angles of 1-sigma ``pos_err`` (Table 1's astrometric error) along the
  tangent-plane axes (RA and Dec directions). This reading of Table 1 (the quoted error applies to
  each axis) reproduces the paper's Crab contributions (Table 2: 500e-6 m/s and 2 km at 1 AU).
- With more pulsars than unknowns the solution is the weighted least squares one (the inverse for
  a square ``H``, as in the paper).

Delta correction with one pulsar: the error along the pulsar direction is
``delta rho - dn . r``.

Velocity and clock drift (reconstructed from the paper's numbers)
-----------------------------------------------------------------
The paper's velocity figures equal its position figures divided by Tobs: Table 2 gives 4.6 km and
1 m/s at Tobs = 5e3 s (4.6 km / 5e3 s = 0.92 m/s) and 1.4 km and 0.03 m/s at 5e4 s (0.028 m/s);
Table 3 gives a clock offset of 100e-6 s and a drift of 20e-9 at 5e3 s (100e-6 / 5e3 = 2e-8); the
Crab's 3.7 km (instrument *and* timing model) goes with 0.07 m/s at 5e4 s. Its pulsar-position
velocity terms are ``dn . v``: 30 km/s times 3.43 mas is 5.0e-4 m/s, the Crab's 500e-6 m/s. So
the paper's velocity estimate differentiates Equation 1 over one observation::

    delta v = H^-1 (delta rho' / Tobs)  -  H^-1 dN v

with ``delta rho'`` a fresh draw of the same range errors (a range-rate error of range error over
Tobs), and the fourth component ``-c delta(drift)``. We follow that derivation. (Physically a
timing-model offset that is constant over Tobs would not enter the velocity; the paper keeps it.)

Uncertainties are RMS values over the trials: ``sqrt(mean |delta r|^2)`` for 3-D position and
velocity (PDOP times sigma for equal range errors), RMS of the scalar otherwise.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ephemeris.constants import C_MPS, DAY_S, JULIAN_YEAR_S
from ephemeris.errors import InputError
from ephemeris.frames import icrf_to_ecliptic
from ephemeris.pulsars import load_catalogue, timing_model_error_s
from sim.analysis.dop import dilution_of_precision

MAS_RAD = np.pi / (180.0 * 3600.0 * 1000.0)

#: Timing-model update windows of the paper (Section 4): 3 months for MSPs, 3 days for the Crab;
#: the other young ('fd') pulsars get the Crab's window.
UPDATE_WINDOW_S = {"ms": 0.25 * JULIAN_YEAR_S, "fd": 3.0 * DAY_S}

SOURCES = ("instrument", "timing_model", "instrument_and_timing_model", "pulsar_position", "total")


class BudgetInputError(InputError):
    """A budget was asked for something it cannot compute (what and why in the message)."""


@dataclass(frozen=True)
class PulsarTerm:
    """What Equation 2 needs of one pulsar.

    Attributes
    ----------
    name : str
    unit_vector : ndarray (3,)
        Direction in the frame of the craft state (ecliptic J2000 for the paper's cases).
    position_error_rad : float
        1-sigma angular error per tangent-plane axis.
    instrument_sigma_m : float
        1-sigma range error of the instrument's TOA for the observation time (c sigma_TOA).
    timing_model_sigma_m : float
        1-sigma range error of the timing model at the end of its update window.
    """

    name: str
    unit_vector: np.ndarray
    position_error_rad: float
    instrument_sigma_m: float
    timing_model_sigma_m: float = 0.0


@dataclass(frozen=True)
class Contribution:
    """1-sigma uncertainties due to one source (or all): None where it does not apply."""

    position_m: float
    velocity_mps: float
    clock_offset_s: float | None = None
    clock_drift: float | None = None

    def as_dict(self) -> dict:
        return {"position_km": self.position_m / 1e3, "velocity_mps": self.velocity_mps,
                "clock_offset_s": self.clock_offset_s, "clock_drift": self.clock_drift}


@dataclass(frozen=True)
class Budget:
    """Result of :func:`propagate`.

    Attributes
    ----------
    mode : str
        ``'delta'`` (one pulsar, along its direction), ``'absolute'`` (good clock) or
        ``'absolute_clock'`` (clock offset estimated).
    pulsars : tuple of str
    tobs_s : float
    pdop, gdop : float or None
        Geometry of the set (None where it does not apply: no DOP for one pulsar, no GDOP with a
        good clock).
    contributions : dict
        Source name (see ``SOURCES``) to :class:`Contribution`.
    trials : int
    """

    mode: str
    pulsars: tuple
    tobs_s: float
    pdop: float | None
    gdop: float | None
    contributions: dict = field(default_factory=dict)
    trials: int = 0

    @property
    def total(self) -> Contribution:
        return self.contributions["total"]

    def as_dict(self) -> dict:
        """The ``xnav budget --json`` document."""
        total = self.total
        return {
            "mode": self.mode, "pulsars": list(self.pulsars), "tobs_s": self.tobs_s,
            "trials": self.trials, "pdop": self.pdop, "gdop": self.gdop,
            "position_km": total.position_m / 1e3, "velocity_mps": total.velocity_mps,
            "clock_offset_s": total.clock_offset_s, "clock_drift": total.clock_drift,
            "budget": {name: c.as_dict() for name, c in self.contributions.items()},
        }


def tangent_basis(unit_vector: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane perpendicular to ``unit_vector``."""
    n = np.asarray(unit_vector, dtype=float)
    pole = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(pole, n)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _rms_norm(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(x * x, axis=-1)))) if x.ndim > 1 else float(
        np.sqrt(np.mean(x * x)))


def propagate(terms: Sequence[PulsarTerm], tobs_s: float, position_m, velocity_mps, *,
              trials: int = 20_000, rng: np.random.Generator | None = None,
              estimate_clock: bool | None = None) -> Budget:
    """Monte Carlo of the paper's Equation 2 for one pulsar set and craft state.

    Parameters
    ----------
    terms : sequence of PulsarTerm
        One pulsar (delta correction), three or more (absolute navigation).
    tobs_s : float
        Observation time per pulsar (s); divides the range errors for the velocity.
    position_m, velocity_mps : array-like (3,)
        Craft state relative to the SSB, in the frame of the unit vectors.
    trials : int
        Monte Carlo draws.
    rng : numpy.random.Generator
        Source of all draws (default: seed 0).
    estimate_clock : bool, optional
        Estimate the clock offset (rows ``[n', 1]``). Default: True for four or more pulsars.

    Returns
    -------
    Budget
    """
    m = len(terms)
    if m == 0 or m == 2:
        raise BudgetInputError(f"budget needs one pulsar (delta correction) or at least three "
                               f"(absolute navigation); got {m}: {[t.name for t in terms]}")
    if not tobs_s > 0:
        raise BudgetInputError(f"observation time must be positive, got {tobs_s} s")
    if trials < 2:
        raise BudgetInputError(f"need at least 2 trials, got {trials}")
    rng = np.random.default_rng(0) if rng is None else rng
    r = np.asarray(position_m, dtype=float).reshape(3)
    v = np.asarray(velocity_mps, dtype=float).reshape(3)
    n = np.array([t.unit_vector for t in terms], dtype=float)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    sig_inst = np.array([t.instrument_sigma_m for t in terms], dtype=float)
    sig_tm = np.array([t.timing_model_sigma_m for t in terms], dtype=float)
    sig_pos = np.array([t.position_error_rad for t in terms], dtype=float)

    # Draws: instrument and timing model for the position solution and (independently) for the
    # velocity solution, and the pulsar-direction errors shared by both.
    inst = rng.standard_normal((trials, m)) * sig_inst
    tm = rng.standard_normal((trials, m)) * sig_tm
    inst_v = rng.standard_normal((trials, m)) * sig_inst
    tm_v = rng.standard_normal((trials, m)) * sig_tm
    dn = np.zeros((trials, m, 3))
    for i in range(m):
        e1, e2 = tangent_basis(n[i])
        a = rng.standard_normal((trials, 2)) * sig_pos[i]
        dn[:, i, :] = a[:, :1] * e1 + a[:, 1:] * e2
    dn_r = dn @ r                      # (trials, m): range error from the direction error
    dn_v = dn @ v

    range_sources = {"instrument": (inst, inst_v), "timing_model": (tm, tm_v),
                     "instrument_and_timing_model": (inst + tm, inst_v + tm_v)}
    contributions = {}
    if m == 1:
        for name, (dp, dv) in range_sources.items():
            contributions[name] = Contribution(_rms_norm(dp[:, 0]), _rms_norm(dv[:, 0] / tobs_s))
        contributions["pulsar_position"] = Contribution(_rms_norm(dn_r[:, 0]),
                                                        _rms_norm(dn_v[:, 0]))
        contributions["total"] = Contribution(_rms_norm(inst[:, 0] + tm[:, 0] - dn_r[:, 0]),
                                              _rms_norm((inst_v[:, 0] + tm_v[:, 0]) / tobs_s
                                                        - dn_v[:, 0]))
        return Budget("delta", tuple(t.name for t in terms), float(tobs_s), None, None,
                      contributions, trials)

    clock = (m >= 4) if estimate_clock is None else bool(estimate_clock)
    k = 4 if clock else 3
    if m < k:
        raise BudgetInputError(f"estimating the clock offset needs at least four pulsars, got {m}")
    dop = dilution_of_precision(n, clock)
    if dop.status != 0:
        raise BudgetInputError(f"pulsar set {[t.name for t in terms]} has a singular geometry")
    h = np.hstack([n, np.ones((m, 1))]) if clock else n
    # Weighted least squares gain (the plain inverse for a square H).
    sig_range = np.sqrt(sig_inst ** 2 + sig_tm ** 2)
    w = 1.0 / np.maximum(sig_range, 1e-3) ** 2
    gain = np.linalg.solve(h.T @ (w[:, None] * h), h.T * w)          # (k, m)

    def solution(dp, dv):
        xp = dp @ gain.T
        xv = (dv / tobs_s) @ gain.T
        return Contribution(
            _rms_norm(xp[:, :3]), _rms_norm(xv[:, :3]),
            _rms_norm(xp[:, 3]) / C_MPS if clock else None,
            _rms_norm(xv[:, 3]) / C_MPS if clock else None)

    for name, (dp, dv) in range_sources.items():
        contributions[name] = solution(dp, dv)
    # solution() divides its velocity input by Tobs; the direction term is already a velocity.
    contributions["pulsar_position"] = solution(-dn_r, -dn_v * tobs_s)
    contributions["total"] = solution(inst + tm - dn_r, inst_v + tm_v - dn_v * tobs_s)
    return Budget("absolute_clock" if clock else "absolute", tuple(t.name for t in terms),
                  float(tobs_s), dop.pdop, dop.gdop if clock else None, contributions, trials)


# --- catalogue adapters -------------------------------------------------------------------------

InstrumentSource = Mapping[str, float] | Callable[[str, float], float]


def _lookup(source, name: str, tobs_s: float, what: str) -> float:
    if callable(source):
        value = source(name, tobs_s)
    else:
        if name not in source:
            raise BudgetInputError(f"no {what} for pulsar {name} "
                                   f"(have: {', '.join(sorted(source))})")
        value = source[name]
    value = float(value)
    if not np.isfinite(value) or value < 0:
        raise BudgetInputError(f"{what} for {name} is {value}; it must be finite and >= 0")
    return value


def ecliptic_unit_vector(pulsar) -> np.ndarray:
    """Ecliptic J2000 unit vector of a catalogue pulsar (from its ICRF unit vector)."""
    return icrf_to_ecliptic(np.asarray(pulsar.unit_vector_icrf, dtype=float))


def default_timing_model_sigma_m(pulsar, windows: Mapping[str, float] = UPDATE_WINDOW_S) -> float:
    """c times ``timing_model_error_s`` at the end of the pulsar's update window."""
    return C_MPS * float(timing_model_error_s(pulsar, windows[pulsar.kind]))


def resolve_pulsars(names: Sequence[str], catalogue: Mapping | None = None) -> list:
    """Catalogue entries for ``names``; unknown names raise with the list of known ones."""
    if catalogue is None:
        catalogue = load_catalogue()
    unknown = [name for name in names if name not in catalogue]
    if unknown:
        raise BudgetInputError(f"unknown pulsar(s) {', '.join(unknown)}; known pulsars: "
                               f"{', '.join(catalogue)}")
    if len(set(names)) != len(names):
        raise BudgetInputError(f"pulsar listed twice in {', '.join(names)}")
    return [catalogue[name] for name in names]


def catalogue_terms(names: Sequence[str], tobs_s: float, instrument: InstrumentSource, *,
                    position_error_mas: Mapping[str, float] | None = None,
                    timing_model: InstrumentSource | None = None,
                    catalogue: Mapping | None = None) -> list[PulsarTerm]:
    """Equation-2 inputs for catalogue pulsars, ecliptic J2000 unit vectors.

    Parameters
    ----------
    names : sequence of str
        Pulsar names as in the catalogue.
    tobs_s : float
        Observation time, passed to the instrument source.
    instrument : mapping name -> sigma_m, or callable (name, tobs_s) -> sigma_m
        The instrument's range error (c sigma_TOA) for each pulsar.
    position_error_mas : mapping, optional
        Overrides of the catalogue's ``pos_err_mas`` (per tangent-plane axis).
    timing_model : mapping or callable, optional
        Timing-model range error (m); default ``c * timing_model_error_s`` at the end of the
        update window (``UPDATE_WINDOW_S``).
    catalogue : mapping, optional
        Name -> Pulsar (default ``ephemeris.pulsars.load_catalogue()``).
    """
    pulsars = resolve_pulsars(names, catalogue)
    overrides = dict(position_error_mas or {})
    terms = []
    for p in pulsars:
        pos_mas = float(overrides.get(p.name, p.pos_err_mas))
        tm = (default_timing_model_sigma_m(p) if timing_model is None
              else _lookup(timing_model, p.name, tobs_s, "timing-model error"))
        terms.append(PulsarTerm(p.name, ecliptic_unit_vector(p), pos_mas * MAS_RAD,
                                _lookup(instrument, p.name, tobs_s, "instrument range error"), tm))
    return terms
