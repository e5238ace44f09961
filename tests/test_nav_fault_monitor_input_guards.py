"""NavFaultMonitor's fault rule, each of its two conditions alone, at its bounds; the codes it
counts; `respond` with a negative elapsed time; ProperTimeIntegral's non-finite increments;
`tdb_minus_tau_poly` against numpy.

Reference: the module's rule (a navigation fault is a run of at least `run_length` consecutive
missed pulses (GATE, TOA_FAILED, TEMPLATE_MISMATCH) spread over at least `min_pulsars`
pulsars; an accepted measurement ends the run; other codes leave it), `respond`'s docstring
(velocity variance dv_sigma^2, position variance dv_sigma^2 elapsed^2, elapsed clipped at 0 by
its code: a variance cannot shrink); ProperTimeIntegral ("one increment per cycle", a
non-finite one skipped by its code); tdb_minus_tau_poly's docstring (coefficients a1.. of
I(t) - I(t0) = a1 x + a2 x^2 + ..., degree dropping below degree + 1 samples), checked against
numpy.polynomial.polynomial.polyfit.
"""

import math

import numpy as np
import pytest

from flightnav.clock import ProperTimeIntegral, tdb_minus_tau_poly
from flightnav.nav_fault_monitor import NavFaultMonitor
from flightnav.status import MeasCode


def _feed(mon, pulsars, code=MeasCode.GATE):
    return [mon.report(p, code) for p in pulsars]


def test_a_long_run_on_too_few_pulsars_is_no_fault():
    mon = NavFaultMonitor(4, run_length=3, min_pulsars=2)
    assert not any(_feed(mon, [1] * 10))                  # run 10 >= 3, one pulsar < 2


def test_enough_pulsars_in_a_run_too_short_is_no_fault():
    mon = NavFaultMonitor(4, run_length=5, min_pulsars=2)
    assert _feed(mon, [0, 1, 2, 3]) == [False] * 4         # 4 pulsars, run 4 < 5
    assert mon.report(0, MeasCode.ACCEPTED) is False
    assert _feed(mon, [1, 2, 3, 0]) == [False] * 4         # the accepted one reset the run


@pytest.mark.parametrize("code", [MeasCode.GATE, MeasCode.TOA_FAILED, MeasCode.TEMPLATE_MISMATCH])
def test_both_conditions_at_their_bounds_are_a_fault(code):
    mon = NavFaultMonitor(4, run_length=3, min_pulsars=2)
    assert _feed(mon, [0, 0, 1], code) == [False, False, True]
    assert mon.n_faults == 1 and mon.run == 0 and not mon.in_run.any()


def test_codes_that_are_no_missed_pulse_leave_the_run():
    mon = NavFaultMonitor(4, run_length=3, min_pulsars=2)
    _feed(mon, [0, 1])
    assert mon.report(2, MeasCode.NONE) is False and mon.run == 2 and not mon.in_run[2]
    assert mon.report(2, MeasCode.GATE) is True


def test_respond_inflates_by_the_documented_variances_and_never_shrinks():
    mon = NavFaultMonitor(2, dv_sigma_mps=2.0)
    P = np.eye(9)
    mon.respond(P, 10.0, 123.0)
    assert np.diag(P)[:6].tolist() == [401.0] * 3 + [5.0] * 3 and mon.last_fault_s == 123.0
    P = np.eye(9)
    mon.respond(P, -10.0, 0.0)
    assert np.diag(P)[:6].tolist() == [1.0] * 3 + [5.0] * 3


def test_proper_time_integral_skips_non_finite_increments():
    p = ProperTimeIntegral()
    for inc in (1e-8, math.nan, 2e-8, math.inf, -math.inf, -0.5e-8):
        p.add(inc)
    assert p.value_s == pytest.approx(2.5e-8, rel=1e-15)


@pytest.mark.parametrize("n, degree", [(6, 2), (6, 3), (2, 2), (3, 2)])
def test_tdb_minus_tau_poly_against_numpy(n, degree):
    t = 1e8 + 2500.0 * np.arange(8)
    x = t - t[0]
    i = 3.0 + 1.6e-8 * x + 2e-17 * x ** 2 + 1e-25 * x ** 3
    got = tdb_minus_tau_poly(t, i, n, degree)
    d = min(degree, n - 1)
    ref = np.polynomial.polynomial.polyfit(x[:n], i[:n] - i[0], d)     # constant ~0 here
    assert got.shape == (d,)
    np.testing.assert_allclose(got[0], ref[1], rtol=1e-6)


def test_tdb_minus_tau_poly_with_one_sample_is_zero():
    assert tdb_minus_tau_poly(np.array([5.0]), np.array([1.0]), 1).tolist() == [0.0]
    assert tdb_minus_tau_poly(np.array([5.0, 6.0]), np.array([1.0, 1.0]), 0).tolist() == [0.0]
