"""Pulse template f(phase) of the TOA estimator: tabulated f, f', f'' and the Fisher information.

Part of the TOA chain (`flightnav.toa`); the template is built once per pulsar at construction.
"""

from __future__ import annotations

import numpy as np

class PulseTemplate:
    """Pulse template f(phase) on [0, 1) with integral 1, tabulated for fast lookup.

    Parameters
    ----------
    samples : array_like (n,)
        f at phases (k + sample_offset)/n, k = 0..n-1 (any positive scale; normalised here to
        mean 1). Point values at k/n (e.g. `profile.evaluate(np.arange(n) / n)`) need offset 0;
        bin means (`PulseProfile.sample(n)`) sit at bin centres: offset 0.5. A wrong offset
        shifts every TOA by offset/n cycles (half a 4096-bin is 4 us for the Crab).
    n_table : int
        Table size for f, f' and f'' (band-limited interpolation of the samples by FFT).
    sample_offset : float
        Position of sample k in units of 1/n beyond k/n.
    """

    def __init__(self, samples, n_table: int = 4096, sample_offset: float = 0.0):
        s = np.asarray(samples, dtype=np.float64)
        if s.ndim != 1 or s.size < 8 or not np.all(np.isfinite(s)) or np.mean(s) <= 0:
            raise ValueError("PulseTemplate: need >= 8 finite samples with a positive mean")
        s = s / np.mean(s)
        spec = np.fft.rfft(s) / s.size
        if sample_offset:
            # sample k is f((k + offset)/n): undo the shift so the series is f on the k/n grid
            spec = spec * np.exp(-2j * np.pi * np.arange(spec.size) * sample_offset / s.size)
        m = int(n_table)
        nh = min(spec.size, m // 2 + 1)
        full = np.zeros(m // 2 + 1, dtype=np.complex128)
        full[:nh] = spec[:nh]
        self.n_table = m
        f = np.fft.irfft(full * m, m)
        df = np.fft.irfft(full * m * (2j * np.pi * np.arange(m // 2 + 1)), m)
        d2f = np.fft.irfft(full * m * (-(2 * np.pi * np.arange(m // 2 + 1)) ** 2), m)
        floor = 1e-6
        if np.min(f) < floor:
            # Ringing of a sharp tabulated template: keep it positive (lambda must be > 0).
            f = np.maximum(f, floor)
            f /= np.mean(f)
        self._f = np.append(f, f[0])
        self._df = np.append(df, df[0])
        self._d2f = np.append(d2f, d2f[0])
        # integral of the linear interpolant from 0 to k/m (trapezoids; 1 at k = m): bin means
        self._cum = np.concatenate(([0.0], np.cumsum(0.5 * (self._f[:-1] + self._f[1:])) / m))
        self.f_min = float(np.min(f))
        self.harmonics = spec[1:nh]          # complex Fourier coefficients c_k, f = 1 + 2 Re sum

    @classmethod
    def from_profile(cls, profile, n: int = 4096, n_table: int = 4096) -> "PulseTemplate":
        """From an `ephemeris.profiles.PulseProfile` (its bin means, placed at bin centres)."""
        return cls(np.asarray(profile.sample(n), dtype=np.float64), n_table=n_table,
                   sample_offset=0.5)

    @classmethod
    def from_function(cls, func, n: int = 4096, n_table: int = 4096) -> "PulseTemplate":
        """Sample a callable f(phase) at k/n."""
        return cls(func(np.arange(n) / n), n_table=n_table)

    def position(self, phase):
        """(i, i + 1, w): the table cells and weight of float64 phases, for `*_at` (one
        position serves the three tables of a likelihood with its derivatives)."""
        u = phase - np.floor(phase)
        pos = u * self.n_table
        i = pos.astype(np.int64)
        np.minimum(i, self.n_table - 1, out=i)
        return i, i + 1, pos - i

    @staticmethod
    def _at(table, position):
        i, i1, w = position
        t0 = table[i]
        return t0 + w * (table[i1] - t0)

    def _lookup(self, table, phase):
        return self._at(table, self.position(phase))

    def evaluate_at(self, position):
        return self._at(self._f, position)

    def derivatives_at(self, position):
        """(f', f'') at a `position`."""
        return self._at(self._df, position), self._at(self._d2f, position)

    def evaluate(self, phase):
        return self._lookup(self._f, np.asarray(phase, dtype=np.float64))

    def derivative(self, phase):
        return self._lookup(self._df, np.asarray(phase, dtype=np.float64))

    def second_derivative(self, phase):
        return self._lookup(self._d2f, np.asarray(phase, dtype=np.float64))

    def integral(self, phase):
        """int_0^phase f (cycles; any real phase): the interpolant `evaluate` uses, exactly."""
        p = np.asarray(phase, dtype=np.float64)
        whole = np.floor(p)
        pos = (p - whole) * self.n_table
        i = pos.astype(np.int64)
        np.minimum(i, self.n_table - 1, out=i)
        w = pos - i
        f0 = self._f[i]
        part = w * (f0 + 0.5 * w * (self._f[i + 1] - f0)) / self.n_table
        return whole * self._cum[-1] + self._cum[i] + part

    def bin_means(self, theta: float, n_bins: int):
        """Mean of f(phase - theta) over each of n_bins equal phase bins of [0, 1)."""
        c = self.integral(np.arange(n_bins + 1) / n_bins - theta)
        return n_bins * np.diff(c)

    def grid(self):
        """(phases, f, f') on the table grid, for integrals over phase."""
        m = self.n_table
        return np.arange(m) / m, self._f[:m], self._df[:m]

    def fisher_cycles2(self, n_counts: float, pulsed_fraction: float) -> np.ndarray:
        """Expected Fisher information of (theta [cycles], a) for N counts with pulsed fraction a.

        I = N int [(a f')^2, -(a f')(f - 1); ., (f - 1)^2] / ((1 - a) + a f) dphi (2x2).
        """
        _, f, df = self.grid()
        a = pulsed_fraction
        g = (1.0 - a) + a * f
        i_tt = np.mean((a * df) ** 2 / g)
        i_ta = np.mean(-(a * df) * (f - 1.0) / g)
        i_aa = np.mean((f - 1.0) ** 2 / g)
        return n_counts * np.array([[i_tt, i_ta], [i_ta, i_aa]])

