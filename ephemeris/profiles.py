"""Pulse-profile templates: the PULSED part of a pulsar's X-ray light curve versus phase.

A template f(phase) on [0, 1) is non-negative and integrates to 1. It is a weighted sum of
wrapped von Mises components (the circular analogue of a Gaussian)

    f(phi) = sum_i w_i exp(k_i (cos 2 pi (phi - mu_i) - 1)) / i0e(k_i),   sum_i w_i = 1,

optionally plus a constant share (a broad "bridge" that never drops to zero). The unpulsed flux
(1 - pulsed fraction) is NOT part of the template: consumers treat it as background.

Templates are stored one per pulsar as small text files (ephemeris/data/profiles/<name>.prof):

    # comment lines (shape, source)
    vonmises  <centre phase>  <FWHM in phase>  <weight>
    constant  <weight>

`evaluate` and `derivative` interpolate linearly in fine precomputed tables of the analytic f and
f' (65536 bins; relative error below 1e-5 for the narrowest template), so 1e6 phases take about
15 ms; `exact=True` evaluates the analytic sums instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.special import i0e

from ephemeris.errors import InputError
from ephemeris.text_files import read_utf8_text



class ProfileFileError(InputError):
    """A malformed profile template file (says which file, line and why)."""


@dataclass(frozen=True)
class VonMises:
    """One component: centre (cycles), full width at half maximum (cycles), weight."""

    centre: float
    fwhm: float
    weight: float

    @property
    def kappa(self) -> float:
        # exp(k (cos x - 1)) = 1/2 at x = pi * fwhm
        return math.log(2.0) / (1.0 - math.cos(math.pi * self.fwhm))


def kappa_to_fwhm(kappa: float) -> float:
    c = 1.0 - math.log(2.0) / kappa
    if c <= -1.0:
        return 1.0
    return math.acos(c) / math.pi


class PulseProfile:
    """A normalised template f(phase), phase in cycles (any real; periodic with period 1)."""

    TABLE_BINS = 65536

    def __init__(self, components, constant: float = 0.0, name: str = "", source: str = ""):
        comps = tuple(components)
        if not comps and constant <= 0.0:
            raise ValueError("a pulse profile needs at least one component")
        for c in comps:
            if not (0.0 < c.fwhm < 1.0):
                raise ValueError(f"component FWHM {c.fwhm} must be in (0, 1) cycles")
            if c.weight <= 0.0:
                raise ValueError(f"component weight {c.weight} must be positive")
        if constant < 0.0:
            raise ValueError("constant share must be >= 0")
        total = sum(c.weight for c in comps) + constant
        self.components = tuple(VonMises(c.centre % 1.0, c.fwhm, c.weight / total) for c in comps)
        self.constant = constant / total
        self.name = name
        self.source = source
        self._centres = np.array([c.centre for c in self.components])
        self._kappas = np.array([c.kappa for c in self.components])
        self._norm = np.array([c.weight / i0e(c.kappa) for c in self.components])
        n = self.TABLE_BINS
        nodes = np.arange(n + 1) / n
        self._f_table = self._exact(nodes, 0)
        self._d_table = self._exact(nodes, 1)
        self._f_steps = np.diff(self._f_table)
        self._d_steps = np.diff(self._d_table)

    # -- analytic -----------------------------------------------------------------------------
    def _exact(self, phase, order: int):
        x = 2.0 * np.pi * (np.asarray(phase, dtype=np.float64)[..., None] - self._centres)
        cos, sin = np.cos(x), np.sin(x)
        g = self._norm * np.exp(self._kappas * (cos - 1.0))
        if order == 0:
            return g.sum(axis=-1) + self.constant
        k = self._kappas
        if order == 1:
            return (g * (-2.0 * np.pi * k * sin)).sum(axis=-1)
        # second derivative
        return (g * (2.0 * np.pi) ** 2 * (k ** 2 * sin ** 2 - k * cos)).sum(axis=-1)

    # -- public -------------------------------------------------------------------------------
    def _interp(self, phase, values, steps):
        p = np.asarray(phase, dtype=np.float64)
        n = self.TABLE_BINS
        u = (p - np.floor(p)) * n
        i = np.minimum(u.astype(np.intp), n - 1)
        return values[i] + (u - i) * steps[i]

    def evaluate(self, phase, exact: bool = False):
        """Template value(s) f(phase) (per cycle); phase in cycles, vectorised."""
        if exact:
            return self._exact(phase, 0)
        return self._interp(phase, self._f_table, self._f_steps)

    __call__ = evaluate

    def derivative(self, phase, exact: bool = False):
        """df/dphase (per cycle^2), analytic; vectorised."""
        if exact:
            return self._exact(phase, 1)
        return self._interp(phase, self._d_table, self._d_steps)

    def sample(self, n_bins: int):
        """Mean of f over each of n_bins equal phase bins (sums to n_bins; integral preserved)."""
        if n_bins < 1:
            raise ValueError("n_bins must be >= 1")
        # Fine midpoint quadrature inside each bin (exact enough: 64 points per bin).
        sub = 64
        edges = (np.arange(n_bins * sub) + 0.5) / (n_bins * sub)
        return self._exact(edges, 0).reshape(n_bins, sub).mean(axis=1)

    @property
    def peak_phase(self) -> float:
        i = int(np.argmax(self._f_table[:-1]))
        return i / self.TABLE_BINS

    def fwhm(self) -> float:
        """Full width at half maximum of the highest peak, measured on the template (cycles)."""
        f = self._f_table[:-1]
        n = len(f)
        i0 = int(np.argmax(f))
        above = np.roll(f, -i0) > 0.5 * f[i0]
        if above.all():
            return 1.0
        right = int(np.argmin(above))              # first bin below half, going forward
        left = int(np.argmin(above[::-1]))         # going backward (bin 0 is the peak)
        return (right + left) / n

    def fisher_information(self, n_source: float, n_background: float, n_grid: int = 8192) -> float:
        """Fisher information on the phase offset (cycles^-2), docs/physics.md section 5."""
        phi = (np.arange(n_grid) + 0.5) / n_grid
        f = self._exact(phi, 0)
        d = self._exact(phi, 1)
        return float(np.mean(n_source ** 2 * d ** 2 / (n_background + n_source * f)))

    def __repr__(self):
        return f"PulseProfile({self.name!r}, {len(self.components)} components)"

    # -- files --------------------------------------------------------------------------------
    @classmethod
    def read(cls, path) -> "PulseProfile":
        path = Path(path)
        text = read_utf8_text(path, lambda why: ProfileFileError(f"{path}: profile template {why}"))
        comps = []
        constant = 0.0
        notes = []
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0].strip()
            if raw.strip().startswith("#"):
                notes.append(raw.strip().lstrip("#").strip())
            if not line:
                continue
            tok = line.split()
            try:
                if tok[0] == "vonmises" and len(tok) == 4:
                    comps.append(VonMises(float(tok[1]), float(tok[2]), float(tok[3])))
                elif tok[0] == "constant" and len(tok) == 2:
                    constant += float(tok[1])
                else:
                    raise ProfileFileError(
                        f"{path}, line {lineno}: expected 'vonmises centre fwhm weight' or "
                        f"'constant weight', got {line!r}")
            except ValueError as exc:
                if isinstance(exc, ProfileFileError):
                    raise
                raise ProfileFileError(f"{path}, line {lineno}: bad number in {line!r}") from None
        try:
            return cls(comps, constant, name=path.stem, source="\n".join(notes))
        except ValueError as exc:
            raise ProfileFileError(f"{path}: {exc}") from None

    def to_text(self) -> str:
        lines = [f"# {s}" for s in self.source.splitlines()]
        for c in self.components:
            lines.append(f"vonmises {c.centre!r} {c.fwhm!r} {c.weight!r}")
        if self.constant:
            lines.append(f"constant {self.constant!r}")
        return "\n".join(lines) + "\n"
