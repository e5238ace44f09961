"""The craft's true oscillator, the clock the fake instrument time-tags photons with.

Not the flight's clock model (`flightnav/clock.py`): this is what the oscillator really does,
which the flight only estimates.
"""

from __future__ import annotations

import math

import numpy as np


class TrueClock:
    """The craft's oscillator: bias b(tau) = b0 + d0 tau + noise (docs/physics.md section 7).

    Noise from the Allan coefficients h0 (white FM) and h_-2 (random-walk FM) is drawn on a grid
    of `step_s` with the exact two-state discrete covariance and interpolated linearly; tau is
    proper time since the scenario start (s).
    """

    def __init__(self, rng: np.random.Generator, duration_s: float, bias0_s: float = 0.0,
                 drift0: float = 0.0, h0: float = 0.0, h_minus2: float = 0.0,
                 step_s: float = 600.0):
        self.bias0_s = float(bias0_s)
        self.drift0 = float(drift0)
        self.h0 = float(h0)
        self.h_minus2 = float(h_minus2)
        n = max(2, int(math.ceil(duration_s / step_s)) + 1)
        self.step_s = float(step_s)
        self._grid = np.arange(n) * self.step_s
        b = np.zeros(n)
        d = np.zeros(n)
        if h0 > 0 or h_minus2 > 0:
            q1, q2 = h0 / 2.0, 2.0 * math.pi ** 2 * h_minus2
            dt = self.step_s
            q = np.array([[q1 * dt + q2 * dt ** 3 / 3, q2 * dt ** 2 / 2],
                          [q2 * dt ** 2 / 2, q2 * dt]])
            lq = np.linalg.cholesky(q + 1e-300 * np.eye(2)) if q2 > 0 else \
                np.array([[math.sqrt(q1 * dt), 0.0], [0.0, 0.0]])
            w = rng.standard_normal((n - 1, 2)) @ lq.T
            # d[k] = d[k-1] + w1[k-1];  b[k] = b[k-1] + d[k-1] dt + w0[k-1]
            d[1:] = np.cumsum(w[:, 1])
            b[1:] = np.cumsum(d[:-1] * dt + w[:, 0])
        self._noise_b = b
        self._noise_d = d

    def bias_s(self, tau_s):
        tau = np.asarray(tau_s, dtype=np.float64)
        return self.bias0_s + self.drift0 * tau + np.interp(tau, self._grid, self._noise_b)

    def drift(self, tau_s):
        tau = np.asarray(tau_s, dtype=np.float64)
        return self.drift0 + np.interp(tau, self._grid, self._noise_d)
