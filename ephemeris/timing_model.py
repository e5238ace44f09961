"""The SSB-side pulsar timing model: pulse phase at the solar-system barycentre for a TDB time.

    phase(t) = sum_k F_k dt^(k+1)/(k+1)!  (k = 0..12)  - PHOFF + glitches + WAVE terms
               [- the same, without PHOFF, at the TZR reference: absolute phase],
    dt = t - PEPOCH - binary_delay(t)

(PHOFF with PINT's sign.) t is a TDB `MissionTime` at the SSB (infinite frequency); the phase
comes back as int64 cycles plus a float64 fraction in [-0.5, 0.5).

Precision: F0 dt reaches 1e11-1e12 cycles, far beyond a float64's 16 digits, so time and phase
are carried in double-double arithmetic (`ephemeris.double_double`): dt is formed exactly from
the MissionTime parts (int64 seconds + fraction), the F_k/(k+1)! are split from their decimal
strings into (hi, lo) pairs, and the polynomial is evaluated with error-free products and sums.
The result is good to ~1e-15 cycles for any epoch within centuries of PEPOCH (far below 1 ns).

Binary delays: `ephemeris.binary_models` (ELL1, ELL1H, DD, BT; PB or FB0..; TEMPO's 1e-12 unit
convention) and `ephemeris.binary_ddk` (DDK, whose annual-orbital parallax depends on where the
photons were seen: `phase(t, observer_ssb_m=...)`, the SSB when not given). Glitches and WAVE
terms: `ephemeris.phase_terms`.

Absolute phase (TZRMJD/TZRSITE/TZRFRQ): the phase is zero (less PHOFF, as in PINT) at the TZR
reference TOA. This model reads a barycentric reference (TZRSITE '@', 'ssb', 'bat', ...) at
infinite frequency, or at a finite TZRFRQ when the file has no frequency-dependent delay; a
reference at an observatory or the geocentre (or one that dispersion would move) is refused by
name and must first be converted on the ground to an SSB infinite-frequency reference
(`xnav par convert`, which asks PINT).

Ground-station uploads: `rebased(new_pepoch)` re-expresses F0/F1/PHOFF at another epoch
(the same phase to ~1e-12 cycles), `with_phase_offset(cycles)` shifts the phase, and
`with_params(...)` replaces fields; all return new models (models are immutable).
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, localcontext

import numpy as np

from ephemeris.binary_ddk import DDKBinary
from ephemeris.binary_models import (BINARY_MODELS, T_SUN_SHAPIRO_S, DDBinary,  # noqa: F401
                                     ELL1Binary, solve_kepler)
from ephemeris.double_double import dd_add, dd_from_decimal, dd_mul, two_sum, wrap_phase
from ephemeris.par_keys import MAX_SPIN_DERIVATIVE, MJD_RANGE, is_frequency_dependent
from ephemeris.parfile import (BARYCENTRE_SITES, ParFile, ParFileError, _is_number,
                               mission_to_mjd_decimal)
from ephemeris.phase_terms import Glitches, Waves
from ephemeris.timescales import MissionTime

_SPIN_RE = re.compile(r"^F(\d+)$")

# The phase guard: a model is evaluated at GUARD_POINTS epochs over its span (START..FINISH if
# the file gives them, else PEPOCH +- GUARD_HALF_SPAN_YR) and over the mission era, and refused
# if a phase is not finite or its cycle count reaches MAX_GUARD_CYCLES (2^53: beyond it a float64
# no longer holds whole cycles, so the phase has lost its precision; a 2 kHz pulsar turns 2^53
# times in 140 kyr), or a binary delay is not finite or beyond MAX_BINARY_DELAY_S (the
# plausibility bound of A1, 2e4 lt-s, plus its eccentricity factor and relativistic terms).
GUARD_HALF_SPAN_YR = 20.0
GUARD_POINTS = 9
# The mission window, where the flight evaluates models: the onboard ephemeris covers
# 2026-01-01 .. 2032-01-01 TDB (`ephemeris.onboard`, `ephemeris.build_onboard`), and the flight
# barycentres only inside it; checked whatever the file's own span.
MISSION_ERA_MJD = (61041.0, 63232.0)
MAX_GUARD_CYCLES = 2.0 ** 53
MAX_BINARY_DELAY_S = 5e4


def spin_derivative_count(par: ParFile) -> int:
    """Number of spin terms F0..Fn used (at least 3, F0..F2); gaps count as zero."""
    found = [int(m.group(1)) for m in map(_SPIN_RE.match, par.keys()) if m]
    return max([2] + [k for k in found if k <= MAX_SPIN_DERIVATIVE]) + 1


def _frequency_dependent_terms(par: ParFile):
    """Keys of non-zero frequency-dependent delays (entries and verbatim lines)."""
    keys = [k for k, e in par.entries.items() if is_frequency_dependent(k)
            and not (_is_number(e.value) and float(e.value.replace("D", "E")) == 0.0)]
    keys += [ln.split()[0].upper() for ln in par.extra_lines
             if is_frequency_dependent(ln.split()[0].upper())]
    return keys


def tzr_reference(par: ParFile):
    """The TZR reference as an SSB TDB MissionTime at infinite frequency, or None.

    Refuses (ParFileError) references this flight-side model cannot place at the SSB."""
    if "TZRMJD" not in par:
        return None
    if "TZRSITE" not in par:
        raise ParFileError(par.source, par.entry("TZRMJD").line, "TZRSITE",
                           "missing: TZRMJD needs TZRSITE")
    site = par["TZRSITE"]
    if site.upper() not in BARYCENTRE_SITES:
        raise ParFileError(par.source, par.entry("TZRSITE").line, "TZRSITE",
                           f"reference TOA at site {site!r} (not the barycentre): convert it on "
                           "the ground to an SSB infinite-frequency reference first "
                           "(xnav par convert)")
    freq = par.get_str("TZRFRQ", "inf")
    finite = freq.lower() != "inf" and 0.0 < float(freq.replace("D", "E")) < math.inf
    dispersive = _frequency_dependent_terms(par)
    if finite and dispersive:
        raise ParFileError(par.source, par.entry("TZRFRQ").line, "TZRFRQ",
                           f"reference TOA at {freq} MHz, moved by {', '.join(dispersive[:4])}: "
                           "convert it on the ground to an infinite-frequency reference first "
                           "(xnav par convert)")
    return par.get_mjd("TZRMJD")


# ---- the timing model ----------------------------------------------------------------------
class TimingModel:
    """Spin (F0..F12, PHOFF at PEPOCH), glitches, WAVE terms, an optional binary delay and the
    TZR absolute-phase reference, from a ParFile."""

    def __init__(self, par: ParFile):
        par.validate()
        self.par = par
        self.name = par.name
        self.pepoch = par.get_mjd("PEPOCH")
        self.f0_hz = par.get_float("F0")
        self.f1 = par.get_float("F1", 0.0)
        self.f2 = par.get_float("F2", 0.0)
        self.n_spin = spin_derivative_count(par)
        self._f_high = [par.get_float(f"F{k}", 0.0) for k in range(3, self.n_spin)]
        with localcontext() as ctx:
            ctx.prec = 50
            coeffs = [par.get_decimal(f"F{k}", 0) / math.factorial(k + 1)
                      for k in range(self.n_spin)]
            self._c = [dd_from_decimal(c) for c in coeffs]
            self._phoff = dd_from_decimal(-par.get_decimal("PHOFF", 0))
        model = par.binary_model
        self.binary = ({**BINARY_MODELS, "DDK": DDKBinary}[model](par) if model else None)
        self.glitches = Glitches.from_par(par)
        self.waves = Waves.from_par(par)
        self._tzr = None
        tzr = tzr_reference(par)
        with np.errstate(all="ignore"):
            if tzr is not None:
                self._tzr = self._phase_dd(tzr, with_phoff=False)
                self._refuse_unless_sane(self._tzr, "the TZR reference TOA")
            self._check_span()

    # -- the phase guard ----------------------------------------------------------------------
    def guard_epochs_mjd(self):
        """The MJDs the phase guard evaluates the model at (see GUARD_HALF_SPAN_YR)."""
        pepoch = float(self.par.get_float("PEPOCH"))
        span = [self._span_mjd(k) for k in ("START", "FINISH")]
        if None not in span:       # START/FINISH are fit bookkeeping: used only when readable
            lo, hi = (min(max(v, MJD_RANGE[0]), MJD_RANGE[1]) for v in span)
        else:
            half = GUARD_HALF_SPAN_YR * 365.25
            lo, hi = pepoch - half, pepoch + half
        return np.concatenate([np.linspace(lo, hi, GUARD_POINTS),
                               np.linspace(*MISSION_ERA_MJD, GUARD_POINTS)])

    def _span_mjd(self, key: str):
        """START or FINISH as a finite MJD, or None (absent or not a plain number)."""
        value = self.par.get_str(key)
        if value is None or not _is_number(value):
            return None
        mjd = float(value.replace("D", "E").replace("d", "e"))
        return mjd if math.isfinite(mjd) else None

    def _refuse_unless_sane(self, phase_dd, where: str, delay=None):
        ph, pl = (np.asarray(v, dtype=np.float64) for v in phase_dd)
        bad = None
        if delay is not None and not np.all(np.isfinite(delay)):
            bad = "the binary delay is not finite"
        elif delay is not None and np.any(np.abs(delay) > MAX_BINARY_DELAY_S):
            bad = (f"the binary delay reaches {np.max(np.abs(delay)):.3g} s "
                   f"(beyond {MAX_BINARY_DELAY_S:g} s: A1 <= 2e4 lt-s and small relativistic terms)")
        elif not (np.all(np.isfinite(ph)) and np.all(np.isfinite(pl))):
            bad = "the phase is not finite"
        elif np.any(np.abs(ph) >= MAX_GUARD_CYCLES):
            bad = (f"the phase reaches {np.max(np.abs(ph)):.3g} cycles (beyond 2^53, where a "
                   "float64 loses whole cycles)")
        if bad:
            raise ParFileError(self.par.source, None, None,
                               f"the model is unusable at {where}: {bad}; check the spin, "
                               "glitch, WAVE and binary fields")

    def _check_span(self):
        """Refuse (ParFileError) a model whose phase is not finite, or beyond 2^53 cycles, or
        whose binary delay is absurd, anywhere over its span and the mission era."""
        mjd = self.guard_epochs_mjd()
        whole = np.floor(mjd)
        t = MissionTime.from_mjd(whole.astype(np.int64), mjd - whole)
        delay = self.binary_delay_s(t)
        ph, pl = self._phase_dd(t)
        if self._tzr is not None:
            ph, pl = dd_add(ph, pl, -self._tzr[0], -self._tzr[1])
        self._refuse_unless_sane((ph, pl), f"MJD {mjd.min():.0f}..{mjd.max():.0f}", delay)

    # -- delays and times ---------------------------------------------------------------------
    @property
    def uses_observer(self) -> bool:
        """True when the phase depends on where the photons were seen (DDK's annual-orbital
        parallax), not on the SSB time alone."""
        return self.binary is not None and self.binary.uses_observer

    def binary_delay_s(self, t: MissionTime, observer_ssb_m=None):
        """Binary delay (s) at SSB time(s) t; zeros for an isolated pulsar. `observer_ssb_m`:
        the observer's SSB position(s) (ICRF, m), used by DDK only; None: at the SSB."""
        if self.binary is None:
            return np.zeros(np.shape(t.sec))
        if self.binary.uses_observer:
            return np.asarray(self.binary.delay(t, observer_ssb_m), dtype=np.float64)
        return np.asarray(self.binary.delay(t), dtype=np.float64)

    def _spin_dt(self, t: MissionTime, delay_s=None):
        """Emission time minus PEPOCH as a double-double (hi, lo) in seconds."""
        n, f = t.diff_parts(self.pepoch)
        f = f - (self.binary_delay_s(t) if delay_s is None else delay_s)
        carry = np.floor(f)
        n = n + carry.astype(np.int64)
        f = f - carry
        return two_sum(n.astype(np.float64), f)

    # -- phase and frequency ------------------------------------------------------------------
    def _phase_dd(self, t: MissionTime, with_phoff: bool = True, observer_ssb_m=None):
        delay = self.binary_delay_s(t, observer_ssb_m)
        dth, dtl = self._spin_dt(t, delay)
        ch, cl = self._c[-1]
        ph, pl = dd_mul(np.full_like(dth, ch), np.full_like(dth, cl), dth, dtl)
        for ch, cl in self._c[-2::-1]:
            ph, pl = dd_add(ph, pl, ch, cl)
            ph, pl = dd_mul(ph, pl, dth, dtl)
        if with_phoff:
            ph, pl = dd_add(ph, pl, *self._phoff)
        if self.glitches is not None or self.waves is not None:
            extra = np.zeros_like(dth)
            if self.glitches is not None:
                extra = extra + self.glitches.phase(t, delay)
            if self.waves is not None:
                extra = extra + self.waves.phase(t, delay)
            ph, pl = dd_add(ph, pl, extra, np.zeros_like(extra))
        return ph, pl

    def phase(self, t: MissionTime, observer_ssb_m=None):
        """Pulse phase at SSB TDB time(s) t: (int64 cycles, float64 fraction in [-0.5, 0.5)).
        `observer_ssb_m`: where the photons were seen (SSB position, ICRF m), for DDK only."""
        ph, pl = self._phase_dd(t, observer_ssb_m=observer_ssb_m)
        if self._tzr is not None:
            ph, pl = dd_add(ph, pl, -self._tzr[0], -self._tzr[1])
        return wrap_phase(ph, pl)

    @property
    def has_absolute_phase(self) -> bool:
        """True when the phase is counted from the file's TZR reference TOA."""
        return self._tzr is not None

    def phase_cycles(self, t: MissionTime, reference: MissionTime):
        """Phase difference phase(t) - phase(reference) as float cycles (for short spans)."""
        k, f = self.phase(t)
        k0, f0 = self.phase(reference)
        return (k - k0).astype(np.float64) + (f - f0)

    def spin_frequency_hz(self, t: MissionTime):
        """Intrinsic spin frequency F(t_emission) (no binary Doppler), glitches and WAVE terms
        included."""
        delay = self.binary_delay_s(t)
        dth, dtl = self._spin_dt(t, delay)
        dt = dth + dtl
        freq = self.f0_hz + self.f1 * dt + 0.5 * self.f2 * dt * dt
        for k, fk in enumerate(self._f_high, start=3):
            freq = freq + fk * dt ** k / math.factorial(k)
        if self.glitches is not None:
            freq = freq + self.glitches.frequency_hz(t, delay)
        if self.waves is not None:
            freq = freq + self.waves.frequency_hz(t, delay)
        return freq

    def delay_rate(self, t: MissionTime, h_s: float = 1.0):
        """d(binary delay)/dt (dimensionless), central difference over +-h_s."""
        if self.binary is None:
            return np.zeros(np.shape(t.sec))
        return (self.binary_delay_s(t + h_s) - self.binary_delay_s(t - h_s)) / (2.0 * h_s)

    def frequency_hz(self, t: MissionTime):
        """Apparent pulse frequency at the SSB, d phase / dt, including the binary Doppler."""
        return self.spin_frequency_hz(t) * (1.0 - self.delay_rate(t))

    # -- uploads ------------------------------------------------------------------------------
    def with_params(self, **values) -> "TimingModel":
        """A new model with the given .par fields replaced (e.g. F0=Decimal(...), PHOFF=0.1)."""
        return TimingModel(self.par.with_values(**values))

    def with_phase_offset(self, cycles) -> "TimingModel":
        """A new model whose phase is this model's phase + `cycles` (PHOFF -= cycles)."""
        with localcontext() as ctx:
            ctx.prec = 50
            phoff = self.par.get_decimal("PHOFF", 0) - Decimal(repr(float(cycles)))
        return self.with_params(PHOFF=phoff)

    def rebased(self, new_pepoch: MissionTime) -> "TimingModel":
        """The same spin model expressed at another PEPOCH: F0, F1 (.. Fn) re-expanded, PHOFF
        carrying the fractional phase (unless the phase is absolute: the TZR reference then
        absorbs the shift), so phases agree with this model's to ~1e-12 cycles (integer cycle
        counts differ). Glitch and WAVE terms have absolute epochs and stay as they are. This is
        what a ground station uploads at an epoch."""
        if np.shape(new_pepoch.sec) != ():
            raise ValueError("rebased: new_pepoch must be a single epoch")
        n, f = new_pepoch.diff_parts(self.pepoch)
        with localcontext() as ctx:
            ctx.prec = 60
            d = Decimal(int(n)) + Decimal(float(f))
            if self.n_spin > 3:
                return self.with_params(**self._rebased_values(d, new_pepoch))
            f0 = self.par.get_decimal("F0")
            f1 = self.par.get_decimal("F1", 0)
            f2 = self.par.get_decimal("F2", 0)
            phi = f0 * d + f1 * d * d / 2 + f2 * d * d * d / 6
            frac = phi - phi.to_integral_value(rounding="ROUND_HALF_EVEN")
            phoff = self.par.get_decimal("PHOFF", 0) - (0 if self._tzr is not None else frac)
            new_f0 = f0 + f1 * d + f2 * d * d / 2
            new_f1 = f1 + f2 * d
            mjd = mission_to_mjd_decimal(new_pepoch)
            values = dict(PEPOCH=mjd.quantize(Decimal("1e-25")), F0=new_f0.quantize(Decimal("1e-30")),
                          F1=new_f1.quantize(Decimal("1e-40")), PHOFF=phoff.quantize(Decimal("1e-30")))
        return self.with_params(**values)

    def _rebased_values(self, d: Decimal, new_pepoch: MissionTime) -> dict:
        """F0..Fn re-expanded by d seconds (Decimal context set by the caller)."""
        fs = [self.par.get_decimal(f"F{k}", 0) for k in range(self.n_spin)]
        phi = sum(fk * d ** (k + 1) / math.factorial(k + 1) for k, fk in enumerate(fs))
        frac = phi - phi.to_integral_value(rounding="ROUND_HALF_EVEN")
        values = {}
        for j in range(self.n_spin):
            new = sum(fs[k] * d ** (k - j) / math.factorial(k - j) for k in range(j, self.n_spin))
            values[f"F{j}"] = new.quantize(Decimal(10) ** (new.adjusted() - 32)) if new else new
        phoff = self.par.get_decimal("PHOFF", 0) - (0 if self._tzr is not None else frac)
        values["PHOFF"] = phoff.quantize(Decimal("1e-30"))
        values["PEPOCH"] = mission_to_mjd_decimal(new_pepoch).quantize(Decimal("1e-25"))
        return values

    def __repr__(self):
        kind = self.binary.name if self.binary else "isolated"
        return f"TimingModel({self.name}, F0={self.f0_hz!r} Hz, {kind})"
