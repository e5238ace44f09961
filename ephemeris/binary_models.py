"""Binary-orbit delays for the SSB timing model, following PINT's stand-alone binary models term
by term so that the two agree to well under a nanosecond:

- ELL1 (Lange et al. 2001; Roemer delay to third order in eccentricity, Zhu et al. 2019)
  with the inverse-timing correction of Damour & Deruelle (1986, eq. 46-52) and the M2/SINI
  Shapiro delay;
- ELL1H: ELL1 with the orthometric Shapiro delay of Freire & Wex (2010): H3 alone (eq. 19,
  third harmonic), H3 + H4 (eq. 19, harmonics 3..max(NHARMS, 7)), H3 + STIGMA (eq. 29, the
  exact log form PINT uses by default);
- DD (Damour & Deruelle 1986): Roemer + Einstein (GAMMA) in the inverse-timing form,
  Shapiro (M2, SINI), periastron advance OMDOT through k = OMDOT / n, PBDOT, EDOT, A1DOT;
  Kepler's equation solved with a bounded Newton loop;
- BT (Blandford & Teukolsky 1976): Roemer + Einstein with the (1 - 2 pi num / (den PB)) factor,
  omega = OM + OMDOT t (no Shapiro delay).

DDK (DD with Kopeikin's orientation terms) is `ephemeris.binary_ddk`. The orbit is given by PB
(+PBDOT) or by orbital frequencies FB0, FB1, ... (orbits = sum FBk t^(k+1)/(k+1)!), plus on
ELL1 orbits PINT's ORBWAVE Fourier terms of the orbital phase (PB, or FB0/FB1; the period is
PINT's pbprime with the waves' rate). TEMPO unit conventions: PBDOT, A1DOT (XDOT) and EDOT with
|value| > 1e-7 are in units of 1e-12; EPS1DOT and EPS2DOT are always in 1e-12 /s (as PINT).
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.constants import DAY_S, JULIAN_YEAR_S
from ephemeris.double_double import two_prod, two_sum
from ephemeris.parfile import ParFile, ParFileError
from ephemeris.par_keys import PLAUSIBLE
from ephemeris.timescales import MissionTime

# G M_sun / c^3 as PINT uses it (IAU 2015 nominal GM_sun), for the binary Shapiro delay.
T_SUN_SHAPIRO_S = 4.925490947641267e-06
M2_MAX_MSUN = PLAUSIBLE["M2"][1]          # companion mass bound (Msun), par_keys
KEPLER_MAX_ITER = 30
KEPLER_TOL_RAD = 1e-15
TEMPO_SCALE_THRESHOLD = 1e-7      # above this a PBDOT-like value is in units of 1e-12
TEMPO_SCALED_KEYS = ("PBDOT", "A1DOT", "EDOT")
EPSDOT_UNIT = 1e-12               # EPS1DOT, EPS2DOT are in 1e-12 /s


def tempo_float(par: ParFile, key: str) -> float:
    """A PBDOT/A1DOT/EDOT value in SI, applying TEMPO's 1e-12 convention."""
    value = par.get_float(key, 0.0)
    if key in TEMPO_SCALED_KEYS and abs(value) > TEMPO_SCALE_THRESHOLD:
        return value * 1e-12
    return value


def _orbital_frequencies(par: ParFile):
    """[FB0, FB1, ...] (Hz, Hz/s, ...) or None; the indices must run 0..n without gaps."""
    found = sorted(int(k[2:]) for k in par.keys() if k.startswith("FB") and k[2:].isdigit())
    if not found:
        return None
    if found != list(range(len(found))):
        raise ParFileError(par.source, None, f"FB{found[-1]}",
                           f"orbital frequencies must be FB0..FBn without gaps, got {found}")
    if "PBDOT" in par:
        raise ParFileError(par.source, par.entry("PBDOT").line, "PBDOT",
                           "not used with FB0..: give the orbital frequency derivative as FB1")
    return [par.get_float(f"FB{k}") for k in found]


class _OrbitalWaves:
    """PINT's ORBWAVE terms: the orbital phase (orbits) plus
    sum_n C_n cos((n + 1) om tw) + S_n sin((n + 1) om tw), tw = t - ORBWAVE_EPOCH (om rad/s)."""

    def __init__(self, om_rad_s, shift_s, cos_terms, sin_terms):
        self.om = om_rad_s
        self.shift_s = shift_s           # ORBWAVE_EPOCH - the orbit epoch (s)
        self.c = np.asarray(cos_terms, dtype=np.float64)
        self.s = np.asarray(sin_terms, dtype=np.float64)

    def _angles(self, tt0):
        tw = np.asarray(tt0, dtype=np.float64) - self.shift_s
        n = np.arange(1, self.c.size + 1).reshape((-1,) + (1,) * np.ndim(tw))
        return n, n * self.om * tw

    def phase_orbits(self, tt0):
        _, x = self._angles(tt0)
        return np.sum(self.c.reshape(x.shape[:1] + (1,) * (x.ndim - 1)) * np.cos(x)
                      + self.s.reshape(x.shape[:1] + (1,) * (x.ndim - 1)) * np.sin(x), axis=0)

    def rate_orbits_per_s(self, tt0):
        n, x = self._angles(tt0)
        shape = x.shape[:1] + (1,) * (x.ndim - 1)
        return np.sum(n * self.om * (-self.c.reshape(shape) * np.sin(x)
                                     + self.s.reshape(shape) * np.cos(x)), axis=0)


def _orbital_waves(par: ParFile, epoch_key: str, fb):
    """The ORBWAVE terms of `par` (None without them), with PINT's rules: ELL1 orbits only,
    C and S pairs numbered 0..n without gaps, PB without PBDOT or FB0 (and FB1) only."""
    keys = [k for k in par.keys() if k.startswith("ORBWAVE")]
    if not keys:
        return None
    first = par.entry(keys[0])
    if epoch_key != "TASC":
        raise ParFileError(par.source, first.line, first.key,
                           f"ORBWAVE terms with binary model {par.binary_model}: PINT models "
                           "them for the ELL1 family only")
    idx = {c: sorted(int(k[8:]) for k in keys if k.startswith(f"ORBWAVE{c}") and k[8:].isdigit())
           for c in "CS"}
    if idx["C"] != list(range(len(idx["C"]))) or idx["C"] != idx["S"] or not idx["C"]:
        raise ParFileError(par.source, first.line, first.key,
                           f"ORBWAVE pairs must be ORBWAVEC0/ORBWAVES0 .. n without gaps, got "
                           f"C {idx['C']} and S {idx['S']}")
    for key in ("ORBWAVE_OM", "ORBWAVE_EPOCH"):
        if key not in par:
            raise ParFileError(par.source, first.line, key, "missing, required by ORBWAVE terms")
    if fb is None and "PBDOT" in par:
        raise ParFileError(par.source, par.entry("PBDOT").line, "PBDOT",
                           "not used with ORBWAVE terms (PINT ignores it): the waves are the "
                           "orbital phase's wander; give FB0/FB1 for a secular change")
    if fb is not None and len(fb) > 2:
        raise ParFileError(par.source, None, f"FB{len(fb) - 1}",
                           "ORBWAVE terms take FB0 and FB1 only (as PINT)")
    n, f = par.get_mjd("ORBWAVE_EPOCH").diff_parts(par.get_mjd(epoch_key))
    return _OrbitalWaves(par.get_float("ORBWAVE_OM"), float(n) + float(f),
                         [par.get_float(f"ORBWAVEC{k}") for k in idx["C"]],
                         [par.get_float(f"ORBWAVES{k}") for k in idx["S"]])


class _Orbit:
    """Shared parts: time since the orbit epoch, orbits with PBDOT, a1(t)."""

    uses_observer = False     # True when the delay depends on the observer's position (DDK)

    def __init__(self, par: ParFile, epoch_key: str):
        self.epoch = par.get_mjd(epoch_key)
        self.fb = _orbital_frequencies(par)
        self.pb_s = par.get_float("PB") * DAY_S if self.fb is None else 1.0 / self.fb[0]
        self.pbdot = tempo_float(par, "PBDOT")
        self.a1 = par.get_float("A1")
        self.a1dot = tempo_float(par, "A1DOT")
        self.tm2 = par.get_float("M2", 0.0) * T_SUN_SHAPIRO_S
        self.sini = par.get_float("SINI", 0.0)
        self.orbwave = _orbital_waves(par, epoch_key, self.fb)

    def since_epoch(self, t: MissionTime):
        """Time since the orbit epoch: float seconds, and the same as a double-double."""
        n, f = t.diff_parts(self.epoch)
        hi, lo = two_sum(n.astype(np.float64), f)
        return hi + lo, hi, lo

    def orbits(self, hi, lo):
        """Orbit count since the epoch as (whole orbits, fraction in [0, 1)).

        The whole orbits are taken off exactly (error-free product) before dividing, so the
        orbital phase keeps full float64 precision after thousands of orbits."""
        if self.fb is not None:
            return self._fb_orbits(hi, lo)
        m = np.floor(hi / self.pb_s)
        p_hi, p_lo = two_prod(m, self.pb_s)
        rem = (hi - p_hi) + (lo - p_lo)
        x = (hi + lo) / self.pb_s
        frac = rem / self.pb_s - 0.5 * self.pbdot * x * x
        if self.orbwave is not None:
            frac = frac + self.orbwave.phase_orbits(hi + lo)
        carry = np.floor(frac)
        return m + carry, frac - carry

    def _fb_orbits(self, hi, lo):
        """sum FBk t^(k+1)/(k+1)!, the FB0 t term as an error-free product."""
        p, e = two_prod(self.fb[0], hi)
        x = hi + lo
        higher = 0.0
        for k in range(len(self.fb) - 1, 0, -1):
            higher = (higher + self.fb[k] / math.factorial(k + 1)) * x
        rest = e + self.fb[0] * lo + higher * x
        m = np.floor(p)
        frac = (p - m) + rest
        if self.orbwave is not None:
            frac = frac + self.orbwave.phase_orbits(x)
        carry = np.floor(frac)
        return m + carry, frac - carry

    def pb(self, tt0):
        """Orbital period (s) at tt0 after the epoch (PINT's pbprime)."""
        if self.orbwave is not None:      # PINT's OrbitWaves / OrbitWavesFBX pbprime
            base = 1.0 / self.pb_s if self.fb is None else self.fb[0] + (
                self.fb[1] * tt0 if len(self.fb) > 1 else 0.0)
            return 1.0 / (base + self.orbwave.rate_orbits_per_s(tt0))
        if self.fb is not None:
            freq = self.fb[-1]
            for k in range(len(self.fb) - 2, -1, -1):
                freq = freq * tt0 / (k + 1) + self.fb[k]
            return 1.0 / freq
        return self.pb_s + self.pbdot * tt0


class ELL1Binary(_Orbit):
    """ELL1 (Lange et al. 2001) as in PINT's ELL1model, with M2/SINI Shapiro delay."""

    name = "ELL1"

    def __init__(self, par: ParFile):
        super().__init__(par, "TASC")
        self.eps1_0 = par.get_float("EPS1")
        self.eps2_0 = par.get_float("EPS2")
        self.eps1dot = par.get_float("EPS1DOT", 0.0) * EPSDOT_UNIT
        self.eps2dot = par.get_float("EPS2DOT", 0.0) * EPSDOT_UNIT

    def delay(self, t: MissionTime):
        tt, hi, lo = self.since_epoch(t)
        _, frac = self.orbits(hi, lo)
        phi = 2.0 * np.pi * frac
        e1 = self.eps1_0 + self.eps1dot * tt
        e2 = self.eps2_0 + self.eps2dot * tt
        a1 = self.a1 + self.a1dot * tt
        s1, c1 = np.sin(phi), np.cos(phi)
        s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
        s3, c3 = np.sin(3 * phi), np.cos(3 * phi)
        s4, c4 = np.sin(4 * phi), np.cos(4 * phi)
        e11, e22, e12 = e1 * e1, e2 * e2, e1 * e2
        # Roemer delay / a1 and its first two derivatives in Phi (Zhu et al. 2019, eq. 1)
        r0 = (s1 + 0.5 * (e2 * s2 - e1 * c2)
              - (5 * e22 * s1 - 3 * e22 * s3 - 2 * e12 * c1 + 6 * e12 * c3
                 + 3 * e11 * s1 + 3 * e11 * s3) / 8.0
              - (5 * e22 * e2 * s2 + 3 * e11 * e2 * s2 - 6 * e1 * e22 * c2 - 4 * e11 * e1 * c2
                 - 4 * e22 * e2 * s4 + 12 * e11 * e2 * s4 + 12 * e1 * e22 * c4
                 - 4 * e11 * e1 * c4) / 12.0)
        r1 = (c1 + e1 * s2 + e2 * c2
              - (5 * e22 * c1 - 9 * e22 * c3 + 2 * e12 * s1 - 18 * e12 * s3
                 + 3 * e11 * c1 + 9 * e11 * c3) / 8.0
              - (10 * e22 * e2 * c2 + 6 * e11 * e2 * c2 + 12 * e1 * e22 * s2 + 8 * e11 * e1 * s2
                 - 16 * e22 * e2 * c4 + 48 * e11 * e2 * c4 - 48 * e1 * e22 * s4
                 + 16 * e11 * e1 * s4) / 12.0)
        r2 = (-s1 + 2 * e1 * c2 - 2 * e2 * s2
              - (-5 * e22 * s1 + 27 * e22 * s3 + 2 * e12 * c1 - 54 * e12 * c3
                 - 3 * e11 * s1 - 27 * e11 * s3) / 8.0
              - (-20 * e22 * e2 * s2 - 12 * e11 * e2 * s2 + 24 * e1 * e22 * c2
                 + 16 * e11 * e1 * c2 + 64 * e22 * e2 * s4 - 192 * e11 * e2 * s4
                 - 192 * e1 * e22 * c4 + 64 * e11 * e1 * c4) / 12.0)
        dre, drep, drepp = a1 * r0, a1 * r1, a1 * r2
        nhat = 2.0 * np.pi / self.pb(tt)
        delay_i = dre * (1 - nhat * drep + (nhat * drep) ** 2 + 0.5 * nhat ** 2 * dre * drepp)
        return delay_i + self.shapiro_delay(phi)

    def shapiro_delay(self, phi):
        if self.tm2:
            return -2.0 * self.tm2 * np.log(1.0 - self.sini * np.sin(phi))
        return 0.0


def solve_kepler(mean_anomaly, ecc):
    """Eccentric anomaly E with E - e sin E = M (bounded Newton loop, vectorised)."""
    m = np.asarray(mean_anomaly, dtype=np.float64)
    e = np.broadcast_to(np.asarray(ecc, dtype=np.float64), m.shape)
    big_e = m + e * np.sin(m)
    for _ in range(KEPLER_MAX_ITER):
        step = (big_e - e * np.sin(big_e) - m) / (1.0 - e * np.cos(big_e))
        big_e = big_e - step
        if np.all(np.abs(step) < KEPLER_TOL_RAD):
            break
    return big_e


class DDBinary(_Orbit):
    """DD (Damour & Deruelle 1986) as in PINT's DDmodel: inverse timing, Einstein, Shapiro."""

    name = "DD"

    def __init__(self, par: ParFile):
        super().__init__(par, "T0")
        self.ecc0 = par.get_float("ECC")
        self.edot = tempo_float(par, "EDOT")
        self.om_rad = np.deg2rad(par.get_float("OM"))
        self.omdot_rad_s = np.deg2rad(par.get_float("OMDOT", 0.0)) / JULIAN_YEAR_S
        self.gamma = par.get_float("GAMMA", 0.0)
        self.dr = par.get_float("DR", 0.0)
        self.dth = par.get_float("DTH", 0.0)
        self.a0 = par.get_float("A0", 0.0)
        self.b0 = par.get_float("B0", 0.0)

    def delay(self, t: MissionTime, observer_ssb_m=None):
        """Binary delay (s) at SSB time(s) t (the observer's position is used by DDK only)."""
        tt, hi, lo = self.since_epoch(t)
        norb, frac = self.orbits(hi, lo)
        mean_anom = 2.0 * np.pi * frac
        e = self.ecc0 + self.edot * tt
        big_e = solve_kepler(mean_anom, e)
        sin_e, cos_e = np.sin(big_e), np.cos(big_e)
        nu = 2.0 * np.arctan(np.sqrt((1.0 + e) / (1.0 - e)) * np.tan(big_e / 2.0))
        nu = np.where(nu < 0.0, nu + 2.0 * np.pi, nu)
        nu = 2.0 * np.pi * norb + nu
        pb = self.pb(tt)
        k = self.omdot_rad_s * pb / (2.0 * np.pi)
        omega = self.om_rad + k * nu
        a1 = self.a1 + self.a1dot * tt
        a1, omega, sini = self.orientation(t, tt, a1, omega, observer_ssb_m)
        sin_w, cos_w = np.sin(omega), np.cos(omega)
        er = e * (1.0 + self.dr)
        eth = e * (1.0 + self.dth)
        alpha = a1 * sin_w
        beta = a1 * np.sqrt(1.0 - eth ** 2) * cos_w
        bg = beta + self.gamma
        dre = alpha * (cos_e - er) + bg * sin_e
        drep = -alpha * sin_e + bg * cos_e
        drepp = -alpha * cos_e - bg * sin_e
        one_m_ecos = 1.0 - e * cos_e
        nhat = 2.0 * np.pi / pb / one_m_ecos
        delay_i = dre * (1 - nhat * drep + (nhat * drep) ** 2 + 0.5 * nhat ** 2 * dre * drepp
                         - 0.5 * e * sin_e / one_m_ecos * nhat ** 2 * dre * drep)
        delay_s = 0.0
        if self.tm2:
            delay_s = -2.0 * self.tm2 * np.log(
                one_m_ecos - sini * (sin_w * (cos_e - e) + np.sqrt(1 - e ** 2) * cos_w * sin_e))
        delay_a = 0.0
        if self.a0 or self.b0:
            delay_a = (self.a0 * (np.sin(omega + nu) + e * sin_w)
                       + self.b0 * (np.cos(omega + nu) + e * cos_w))
        return delay_i + delay_s + delay_a

    def orientation(self, t, tt, a1, omega, observer_ssb_m):
        """(a1, omega, sin i) as the delay uses them; DD's own (DDK adds Kopeikin's terms)."""
        return a1, omega, self.sini


class ELL1HBinary(ELL1Binary):
    """ELL1 with the orthometric Shapiro delay (Freire & Wex 2010) as in PINT's ELL1H model."""

    name = "ELL1H"

    def __init__(self, par: ParFile):
        super().__init__(par)
        self.h3 = par.get_float("H3")
        self.stigma = par.get_float("STIGMA") if "STIGMA" in par else None
        self.harmonics = [3]
        if self.stigma is None and "H4" in par:
            h4 = par.get_float("H4")
            if self.h3 == 0.0 and h4 != 0.0:
                raise ParFileError(par.source, par.entry("H4").line, "H4",
                                   "H4 needs a non-zero H3")
            self.stigma = 0.0 if self.h3 == 0.0 else h4 / self.h3
            self.harmonics = list(range(3, max(int(par.get_float("NHARMS", 7)), 7) + 1))
            self.exact = False
        else:
            self.exact = self.stigma is not None
        if self.exact and self.stigma <= 0.0:
            raise ParFileError(par.source, par.entry("STIGMA").line, "STIGMA", "must be positive")
        if not self.exact and self.stigma is not None and not 0.0 <= self.stigma < 1.0:
            raise ParFileError(par.source, par.entry("H4").line, "H4",
                               f"H4/H3 = {self.stigma:g} is the orthometric ratio stigma, which "
                               "is in [0, 1) (Freire & Wex 2010)")
        if self.exact and self.h3 != 0.0:
            # H3 = T_sun M2 stigma^3: the companion mass it implies must be a star's
            # (par_keys.PLAUSIBLE's M2 bound, 100 Msun).
            s3 = self.stigma ** 3
            if s3 == 0.0 or self.h3 / s3 > M2_MAX_MSUN * T_SUN_SHAPIRO_S:
                raise ParFileError(par.source, par.entry("STIGMA").line, "STIGMA",
                                   f"{self.stigma:g} with H3 = {self.h3:g} s implies a companion "
                                   f"mass H3 / (T_sun STIGMA^3) above {M2_MAX_MSUN:g} Msun")

    def shapiro_delay(self, phi):
        if self.exact and self.h3 == 0.0:
            return np.zeros(np.shape(phi))
        if self.exact:        # Freire & Wex eq. 29, all harmonics
            s = self.stigma
            return -2.0 * self.h3 / s ** 3 * np.log(1.0 + s * s - 2.0 * s * np.sin(phi))
        s = self.stigma or 0.0
        total = 0.0           # eq. 19: harmonics from the third, coefficients eq. 13 / s^3
        for k in self.harmonics:
            if k % 2:
                total = total + (-1) ** ((k + 1) // 2) * 2.0 / k * s ** (k - 3) * np.sin(k * phi)
            else:
                total = total + (-1) ** ((k + 2) // 2) * 2.0 / k * s ** (k - 3) * np.cos(k * phi)
        return -2.0 * self.h3 * total


class BTBinary(_Orbit):
    """BT (Blandford & Teukolsky 1976) as in PINT's BTmodel."""

    name = "BT"

    def __init__(self, par: ParFile):
        # M2/SINI (no Shapiro delay in BT) are refused by ParFile.validate, with every key
        # a model does not use (ephemeris.parfile.BINARY_MODEL_KEYS)
        super().__init__(par, "T0")
        self.ecc0 = par.get_float("ECC", 0.0)
        self.edot = tempo_float(par, "EDOT")
        self.om_rad = np.deg2rad(par.get_float("OM", 0.0))
        self.omdot_rad_s = np.deg2rad(par.get_float("OMDOT", 0.0)) / JULIAN_YEAR_S
        self.gamma = par.get_float("GAMMA", 0.0)

    def delay(self, t: MissionTime):
        tt, hi, lo = self.since_epoch(t)
        _, frac = self.orbits(hi, lo)
        e = self.ecc0 + self.edot * tt
        big_e = solve_kepler(2.0 * np.pi * frac, e)
        sin_e, cos_e = np.sin(big_e), np.cos(big_e)
        omega = self.om_rad + self.omdot_rad_s * tt
        sin_w, cos_w = np.sin(omega), np.cos(omega)
        a1 = self.a1 + self.a1dot * tt
        root = np.sqrt(1.0 - e * e)
        delay_l = a1 * sin_w * (cos_e - e) + (a1 * cos_w * root + self.gamma) * sin_e
        num = a1 * cos_w * root * cos_e - a1 * sin_w * sin_e
        return delay_l * (1.0 - 2.0 * np.pi * num / ((1.0 - e * cos_e) * self.pb(tt)))


BINARY_MODELS = {"ELL1": ELL1Binary, "ELL1H": ELL1HBinary, "DD": DDBinary, "BT": BTBinary}
