"""scipy's DOP853 that announces, before each step, the epochs at which the step will call the
right-hand side.

A DOP853 step of size h from t calls the right-hand side at t + c_s h (11 stages), at t + h and,
for the dense output of an accepted step, at 3 more t + c h: all known once h is chosen. The
truth's right-hand side (`sim.truth.dynamics.TruthDynamics.announce`) evaluates what depends on
the epoch alone (the bodies' positions, the unmodelled acceleration) for the 15 of them in one
vectorised pass, instead of one pass of small numpy calls per stage.

`_step_impl` is scipy's `RungeKutta._step_impl` (scipy 1.17) with one line added, the
announcement; the epochs announced are computed by the very expressions scipy's `rk_step` and
`DOP853._dense_output_impl` use (``t + c * h``, ``t + h``), elementwise, so the same doubles.
Everything else (stages, error norm, step control, dense output) is scipy's own code, so the
solution is scipy's bit for bit (`tests/test_truth_propagator.py` compares them).
"""

from __future__ import annotations

import numpy as np
import scipy
from scipy.integrate import DOP853

# the scipy releases whose `RungeKutta._step_impl` the step below copies; with another release
# (or if its private module moved) the truth integrates with plain DOP853 and no announcement:
# the same method, one pass of small numpy calls per stage instead of one per step
COPIED_FROM_SCIPY = ("1.17",)
try:
    # scipy's step-control constants and stage loop (private module: the step below is its copy)
    from scipy.integrate._ivp.rk import MAX_FACTOR, MIN_FACTOR, SAFETY, rk_step
    MATCHES_SCIPY = ".".join(scipy.__version__.split(".")[:2]) in COPIED_FROM_SCIPY
except ImportError:                                 # pragma: no cover (another scipy layout)
    MATCHES_SCIPY = False


class StageEpochDOP853(DOP853):
    """DOP853 calling ``announce(epochs)`` before each step attempt (solve_ivp option
    ``announce``: a callable taking a 1-d array of the times of the step's right-hand sides)."""

    def __init__(self, fun, t0, y0, t_bound, announce=None, **options):
        super().__init__(fun, t0, y0, t_bound, **options)
        self._announce = announce

    def _stage_epochs(self, t, h):
        """The epochs of the right-hand sides of a step of size h from t, in call order:
        `rk_step`'s stages (t + c h) and its end (t + h), then the dense output's extra stages."""
        return np.concatenate([t + self.C[1:] * h, [t + h], t + self.C_EXTRA * h])

    def _step_impl(self):
        t = self.t
        y = self.y

        max_step = self.max_step
        rtol = self.rtol
        atol = self.atol

        min_step = 10 * np.abs(np.nextafter(t, self.direction * np.inf) - t)

        if self.h_abs > max_step:
            h_abs = max_step
        elif self.h_abs < min_step:
            h_abs = min_step
        else:
            h_abs = self.h_abs

        step_accepted = False
        step_rejected = False

        while not step_accepted:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP

            h = h_abs * self.direction
            t_new = t + h

            if self.direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound

            h = t_new - t
            h_abs = np.abs(h)

            if self._announce is not None:              # the one line added to scipy's step
                self._announce(self._stage_epochs(t, h))
            y_new, f_new = rk_step(self.fun, t, y, self.f, h, self.A,
                                   self.B, self.C, self.K)
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            error_norm = self._estimate_error_norm(self.K, h, scale)

            if error_norm < 1:
                if error_norm == 0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR,
                                 SAFETY * error_norm ** self.error_exponent)

                if step_rejected:
                    factor = min(1, factor)

                h_abs *= factor

                step_accepted = True
            else:
                h_abs *= max(MIN_FACTOR,
                             SAFETY * error_norm ** self.error_exponent)
                step_rejected = True

        self.h_previous = h
        self.y_old = y

        self.t = t_new
        self.y = y_new

        self.h_abs = h_abs
        self.f = f_new

        return True, None
