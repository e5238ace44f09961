"""SSB timing model: phase precision, binary delays, uploads, and agreement with PINT."""

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ephemeris.constants import DAY_S
from ephemeris.parfile import ParFile, ParFileError
from ephemeris.pulsars import load_catalogue
from ephemeris.timescales import MissionTime
from ephemeris.timing_model import TimingModel, solve_kepler


@pytest.fixture(scope="module")
def cat():
    return load_catalogue()


def _decimal_phase(par, t: MissionTime):
    """Reference spin phase of an isolated pulsar in 60-digit Decimal arithmetic."""
    n, f = t.diff_parts(par.get_mjd("PEPOCH"))
    with localcontext() as ctx:
        ctx.prec = 60
        dt = Decimal(int(n)) + Decimal(float(f))
        f0, f1, f2 = (par.get_decimal(k, 0) for k in ("F0", "F1", "F2"))
        phi = f0 * dt + f1 * dt * dt / 2 + f2 * dt * dt * dt / 6 - par.get_decimal("PHOFF", 0)
        k = phi.to_integral_value(rounding="ROUND_HALF_EVEN")
        return int(k), float(phi - k)


@settings(max_examples=80, deadline=None)
@given(sec=st.integers(-1_500_000_000, 1_500_000_000), frac=st.floats(0.0, 0.999999999))
def test_isolated_phase_matches_exact_arithmetic(cat, sec, frac):
    # B1937+21 (642 Hz) and the Crab (F2 != 0), up to ~50 years from PEPOCH: 1e12 cycles.
    for name in ("B1937+21", "B0531+21"):
        psr = cat[name]
        t = MissionTime(np.int64(sec), frac)
        k, f = psr.timing_model.phase(t)
        k_ref, f_ref = _decimal_phase(psr.par, t)
        d = (int(k) - k_ref) + (float(f) - f_ref)
        assert abs(d) < 1e-9, (name, d)   # < 1.6 ps for B1937+21
        assert -0.5 <= float(f) < 0.5


def test_phase_is_vectorised_and_wrapped(cat):
    tm = cat["J1012+5307"].timing_model
    t = MissionTime(np.arange(1000, dtype=np.int64) * 997 + 850_000_000, 0.123)
    k, f = tm.phase(t)
    assert k.dtype == np.int64 and f.shape == (1000,)
    assert np.all((f >= -0.5) & (f < 0.5))
    assert np.all(np.diff(k) > 0)


@pytest.mark.parametrize("name", ["B1937+21", "J0437-4715", "J1012+5307", "J0218+4232"])
def test_frequency_is_the_phase_rate(cat, name):
    tm = cat[name].timing_model
    t = MissionTime(np.int64(870_000_000) + np.arange(5) * 20_000, 0.5)
    h = 0.05
    rate = tm.phase_cycles(t + h, t - h) / (2 * h)
    assert np.allclose(rate, tm.frequency_hz(t), rtol=0, atol=1e-9)


def test_binary_delay_amplitudes(cat):
    for name in ("J0437-4715", "J1012+5307", "J0218+4232"):
        tm = cat[name].timing_model
        b = tm.binary
        t = MissionTime(np.int64(870_000_000) + np.arange(4000, dtype=np.int64)
                        * int(b.pb_s / 3997), 0.0)
        d = tm.binary_delay_s(t)
        assert np.max(np.abs(d)) == pytest.approx(b.a1, rel=2e-4), name
        # Doppler of the apparent frequency: F0 * 2 pi x / PB
        f = tm.frequency_hz(t)
        amp = 0.5 * (f.max() - f.min())
        assert amp == pytest.approx(tm.f0_hz * 2 * math.pi * b.a1 / b.pb_s, rel=2e-3), name


def test_kepler_solver_converges():
    m = np.linspace(-10, 10, 2001)
    for e in (0.0, 1e-5, 0.1, 0.6, 0.9):
        big_e = solve_kepler(m, e)
        assert np.max(np.abs(big_e - e * np.sin(big_e) - m)) < 1e-13


def test_dd_and_ell1_agree_for_a_nearly_circular_orbit(cat):
    """J0437-4715's orbit written both ways (without OMDOT): the models differ by the constant
    -(3/2) x eps1 that ELL1 drops (Lange et al. 2001; absorbed in the spin phase) plus O(x e^2)."""
    par = cat["J0437-4715"].par.copy().remove("OMDOT").remove("PBDOT")
    dd = TimingModel(par)
    e, om = par.get_float("ECC"), math.radians(par.get_float("OM"))
    pb_d = par.get_float("PB")
    with localcontext() as ctx:
        ctx.prec = 40
        tasc = par.get_decimal("T0") - Decimal(repr(om / (2 * math.pi) * pb_d))
    ell1_par = par.copy().remove("T0").remove("ECC").remove("OM")
    ell1_par.set("BINARY", "ELL1").set("TASC", tasc)
    ell1_par.set("EPS1", e * math.sin(om)).set("EPS2", e * math.cos(om))
    ell1 = TimingModel(ParFile.parse(ell1_par.to_text()))
    t = MissionTime(np.int64(870_000_000) + np.arange(3000, dtype=np.int64) * 331, 0.0)
    diff = dd.binary_delay_s(t) - ell1.binary_delay_s(t)
    constant = -1.5 * par.get_float("A1") * e * math.sin(om)
    assert abs(constant) > 1e-6
    assert np.max(np.abs(diff - constant)) < 5e-9
    assert np.max(np.abs(dd.binary_delay_s(t))) > 3.3


def test_rebased_model_keeps_the_phase(cat):
    for name in ("B1937+21", "B0531+21", "J0437-4715"):
        tm = cat[name].timing_model
        new_epoch = MissionTime(np.int64(883_000_000), 0.375)
        up = tm.rebased(new_epoch)
        assert up.pepoch == new_epoch or abs(up.pepoch - new_epoch) < 1e-12
        t = new_epoch + np.linspace(-90, 90, 41) * DAY_S
        _, f_old = tm.phase(t)
        _, f_new = up.phase(t)
        dphi = (f_new - f_old + 0.5) % 1.0 - 0.5
        assert np.max(np.abs(dphi)) < 1e-9, name
        # F0 at the new epoch is the old model's spin frequency there
        assert up.f0_hz == pytest.approx(float(tm.spin_frequency_hz(new_epoch)), rel=1e-13)
        # and the phase at the new PEPOCH (isolated) is -PHOFF only
        if tm.binary is None:
            k, f = up.phase(new_epoch)
            assert int(k) == 0 or abs(float(f) + up.par.get_float("PHOFF")) < 1e-9


def test_phase_offset_and_params(cat):
    tm = cat["J0030+0451"].timing_model
    t = MissionTime(np.int64(880_000_000) + np.arange(10), 0.0)
    _, f0 = tm.phase(t)
    _, f1 = tm.with_phase_offset(0.125).phase(t)
    assert np.allclose((f1 - f0) % 1.0, 0.125, atol=1e-12)
    faster = tm.with_params(F0=Decimal(tm.par["F0"]) + Decimal("1e-9"))
    assert faster.f0_hz > tm.f0_hz
    with pytest.raises(ParFileError, match="bad number"):
        tm.with_params(F1="fast")
    with pytest.raises(ParFileError, match="unknown binary model"):
        cat["J1012+5307"].timing_model.with_params(BINARY="DDGR")


def test_agrees_with_pint_at_a_few_epochs(cat):
    """Our phases equal PINT's for barycentric TDB TOAs (offline, DE421 from the local file)."""
    pytest.importorskip("pint")
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "bench_timing_model", Path(__file__).resolve().parents[1] / "benchmarks" / "timing_model.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.setup_pint_offline()
    mjd_int, mjd_frac = bench.epochs(40, seed=7)
    for name in bench.PULSARS:
        r = bench.compare(name, mjd_int, mjd_frac)
        assert r["max_integer_cycle_mismatch"] == 0, name
        # PINT holds TDB as a long-double MJD: ~0.3 ns resolution; we must be within 2 ns.
        assert r["max_phase_error_ns"] < 2.0, (name, r)
        assert r["max_delay_difference_ns"] < 1.0, (name, r)


def test_spin_derivative_count_is_at_least_three_and_counts_gaps():
    # reference: its docstring, "number of spin terms F0..Fn used (at least 3, F0..F2); gaps
    # count as zero": F0 alone uses F0..F2, F5 alone F0..F5
    from ephemeris.timing_model import spin_derivative_count

    base = "PSR J1000+2000\nRAJ 10:00:00.0\nDECJ +20:00:00.0\nF0 100.0\nPEPOCH 58000\n"
    assert spin_derivative_count(ParFile.parse(base)) == 3
    assert spin_derivative_count(ParFile.parse(base + "F1 -1e-15\n")) == 3
    assert spin_derivative_count(ParFile.parse(base + "F2 1e-26\n")) == 3
    assert spin_derivative_count(ParFile.parse(base + "F3 1e-36\n")) == 4
    assert spin_derivative_count(ParFile.parse(base + "F5 1e-50\n")) == 6
    assert TimingModel(ParFile.parse(base)).n_spin == 3
