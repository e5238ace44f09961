"""The fake X-ray instrument that feeds the driver, and the onboard clock it time-tags with.

Two instruments (paper section 5 and Table 1; docs/physics.md section 4), each pointing at one pulsar
at a time:

- `FocusingInstrument`: the paper's focusing telescope, effective area 0.005 m^2 (MIXS-T,
  Fraser et al. 2010) with the improved PSF, 3x narrower than MIXS-T (paper Fig. 3:
  3.6 arcmin FWHM). Background = cosmic X-ray background (2.7e-3 ph/cm^2/s/deg^2, 2-10 keV)
  inside the source region (a circle of radius one FWHM) + detector particle background in the
  focal-plane pixels of that region + the unpulsed part of the pulsar's flux (for the Crab that
  includes the nebula inside the PSF).
- `CollimatedInstrument`: same effective area, a 1 deg^2 field: the CXB over the whole field plus
  the particle background of a detector as large as the collecting area.

Every parameter is an attribute with its source in `PARAMETER_SOURCES`. Time resolution
quantises the clock reading; dead time removes an event that follows the previous event by less
than the dead time (exact when the dead-time fraction is small: the Crab at 77 ph/s and 1 us
loses 8e-5).

Event generation for one dwell along a true trajectory (`generate_dwell`):
pulse phase at the SSB -> SSB TDB -> craft TDB (Roemer + parallax + Shapiro, inverted through
a per-segment series of the exact forward map and a Newton step) -> craft proper time
(`Trajectory.tdb_minus_tau_s`) -> onboard clock reading (int64 ns, `TrueClock`). Source
photons: pulse numbers uniform over the dwell's phase span, phases within the pulse drawn from
the template by inverse CDF (photons uniform in phase is exact for a constant flux: the rate per
unit time follows dphase/dt). Background photons: uniform in time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ephemeris.planets import default_de421
from ephemeris.timescales import MissionTime
from sim.truth.light_time import true_direction_at, true_ssb_delay_s
from sim.truth.photon_segments import events_batched, events_per_segment, SegmentGrid
from sim.truth.true_clock import TrueClock

EVENT_DTYPE = np.dtype([("clock_ns", np.int64), ("energy_kev", np.float32), ("flags", np.uint8)])

CXB_PH_CM2_S_DEG2 = 2.7e-3     # docs/physics.md section 4 (2-10 keV)
MIXS_T_AREA_CM2 = 50.0         # paper sections 3-5: Aeff = 0.005 m^2

PARAMETER_SOURCES = {
    "effective_area_cm2": "paper sections 3 and 5: Aeff = 0.005 m^2 (BepiColombo MIXS-T)",
    "psf_fwhm_arcmin": "paper section 5, Fig. 3: 3.6 arcmin FWHM, 3x narrower than MIXS-T",
    "region_radius_fwhm": "choice: source region radius = 1 FWHM (94% of a Gaussian PSF)",
    "cxb_ph_cm2_s_deg2": "docs/physics.md section 4: CXB 2.7e-3 ph/cm^2/s/deg^2 in 2-10 keV",
    "detector_bkg_counts_s_cm2": "assumed (U): 1e-2 counts/s/cm^2 of detector, 2-10 keV, "
                                 "deep-space particle background of an SDD (order of XMM/MIXS "
                                 "quiescent levels)",
    "focal_length_m": "MIXS-T focal length 1.0 m (Fraser et al. 2010) (U)",
    "fov_deg2": "docs/physics.md section 4 / paper Table 1: collimator field about 1 deg^2",
    "quantum_efficiency": "SDD in 2-10 keV (U): 0.9, sets the collimator's detector area",
    "time_resolution_ns": "paper section 5 requirement < 1 us, goal < 300 ns: 100 ns",
    "dead_time_ns": "SDD readout (U): 1 us",
}


@dataclass
class _Detector:
    """What both instrument kinds share: area, background rates, time tagging."""

    effective_area_cm2: float = MIXS_T_AREA_CM2
    cxb_ph_cm2_s_deg2: float = CXB_PH_CM2_S_DEG2
    detector_bkg_counts_s_cm2: float = 1e-2
    time_resolution_ns: int = 100
    dead_time_ns: int = 1000


@dataclass
class FocusingInstrument(_Detector):
    """Focusing telescope of the paper's section 5 (parameters: see PARAMETER_SOURCES)."""

    psf_fwhm_arcmin: float = 3.6
    region_radius_fwhm: float = 1.0
    focal_length_m: float = 1.0
    name: str = "focusing"

    @property
    def region_deg2(self) -> float:
        r_deg = self.region_radius_fwhm * self.psf_fwhm_arcmin / 60.0
        return math.pi * r_deg * r_deg

    @property
    def detector_region_cm2(self) -> float:
        r_cm = self.focal_length_m * math.radians(self.region_radius_fwhm * self.psf_fwhm_arcmin
                                                  / 60.0) * 100.0
        return math.pi * r_cm * r_cm

    def background_ph_cm2_s(self) -> float:
        """Sky + detector background in the source region, per cm^2 of effective area."""
        sky = self.cxb_ph_cm2_s_deg2 * self.region_deg2
        det = self.detector_bkg_counts_s_cm2 * self.detector_region_cm2 / self.effective_area_cm2
        return sky + det


@dataclass
class CollimatedInstrument(_Detector):
    """Collimated detector with a ~1 deg^2 field and the same effective area."""

    fov_deg2: float = 1.0
    quantum_efficiency: float = 0.9
    name: str = "collimated"

    def background_ph_cm2_s(self) -> float:
        sky = self.cxb_ph_cm2_s_deg2 * self.fov_deg2
        det_area = self.effective_area_cm2 / self.quantum_efficiency
        return sky + self.detector_bkg_counts_s_cm2 * det_area / self.effective_area_cm2


def make_instrument(kind: str):
    if kind == "focusing":
        return FocusingInstrument()
    if kind == "collimated":
        return CollimatedInstrument()
    raise ValueError(f"unknown instrument {kind!r}: expected 'focusing' or 'collimated'")




# -- dwell generation ------------------------------------------------------------------------------

@dataclass
class DwellTruth:
    """What the simulator knows about a generated dwell (never given to the flight code)."""

    events: np.ndarray
    is_source: np.ndarray
    t_start: MissionTime
    duration_s: float
    n_source: int
    n_background: int
    n_dead: int
    start_clock_ns: int
    end_clock_ns: int
    extra: dict = field(default_factory=dict)


class _InverseCdf:
    def __init__(self, profile, n=65536):
        grid = (np.arange(8192) + 0.5) / 8192
        f = np.maximum(np.asarray(profile.evaluate(grid), dtype=np.float64), 0.0)
        cdf = np.concatenate([[0.0], np.cumsum(f)])
        cdf /= cdf[-1]
        u = np.linspace(0.0, 1.0, n + 1)
        self.table = np.interp(u, cdf, np.arange(8193) / 8192)
        self.n = n

    def draw(self, uniforms):
        pos = uniforms * self.n
        i = pos.astype(np.int64)
        np.minimum(i, self.n - 1, out=i)
        w = pos - i
        return self.table[i] + w * (self.table[i + 1] - self.table[i])


_ICDF_CACHE = {}


def inverse_cdf(profile):
    key = id(profile)
    if key not in _ICDF_CACHE:
        _ICDF_CACHE[key] = (profile, _InverseCdf(profile))
    return _ICDF_CACHE[key][1]


_NODES_TO_CHEB = {}


def _nodes_to_cheb(degree: int) -> np.ndarray:
    """Values at the degree+1 Chebyshev nodes -> Chebyshev coefficients (interpolation)."""
    m = _NODES_TO_CHEB.get(degree)
    if m is None:
        k = degree + 1
        nodes = -np.cos((2 * np.arange(k) + 1) * np.pi / (2 * k))
        m = _NODES_TO_CHEB[degree] = np.polynomial.chebyshev.chebfit(nodes, np.eye(k), degree)
    return m


def generate_dwell(rng: np.random.Generator, instrument, pulsar, truth_phase, trajectory,
                   t_start: MissionTime, duration_s: float, t0: MissionTime, clock: TrueClock,
                   source_flux_ph_cm2_s: float, pulsed_fraction: float,
                   extra_background_ph_cm2_s: float = 0.0, sun_position=None,
                   segment_s: float = 1000.0, degree: int = 10, per_segment: bool = False,
                   extra_transfer_s=None):
    """Photon events of one dwell (see the module docstring).

    Parameters
    ----------
    truth_phase : object with `phase(t_ssb: MissionTime) -> (cycles, frac)`
        The pulsar's true phase (`sim.truth.pulsars.PulsarTruth` or a bare TimingModel).
    trajectory : sim.truth.kinematics.Trajectory
        True craft trajectory; t0 must be its proper-time zero point (t_start_s).
    t_start : MissionTime
        Craft-TDB start of the dwell.
    source_flux_ph_cm2_s, pulsed_fraction : float
        Pulsar flux (pulsed + unpulsed) and pulsed fraction; the unpulsed part is background.
    sun_position : callable or None
        r_sun(t_s float array) -> (..., 3); default DE421.
    per_segment : bool
        The previous segment-by-segment loop (`sim.truth.photon_segments`): same events, slower.
    extra_transfer_s : callable or None
        f(r_m (N, 3), t_s (N,), n_hat (N, 3)) -> seconds added to the craft-to-SSB transfer
        t_SSB - t_craft (`sim.truth.mismatch.delay_hooks`); None: nothing added.
    """
    area = instrument.effective_area_cm2
    rate_src = source_flux_ph_cm2_s * pulsed_fraction * area
    rate_bkg = (instrument.background_ph_cm2_s() + extra_background_ph_cm2_s
                + source_flux_ph_cm2_s * (1.0 - pulsed_fraction)) * area
    if sun_position is None:
        eph = default_de421()

        def sun_position(ts):
            return eph.posvel("sun", ts)[0]
    dist = pulsar.distance_m
    t_start_s = float(t_start.to_seconds())

    n_seg = max(1, int(math.ceil(duration_s / segment_s)))
    seg = duration_s / n_seg
    k = degree + 1
    cheb = -np.cos((2 * np.arange(k) + 1) * np.pi / (2 * k))
    x_nodes = (np.arange(n_seg)[:, None] + 0.5 * (cheb[None, :] + 1.0)) * seg
    x_edges = np.arange(n_seg + 1) * seg
    x_all = np.concatenate([x_edges, x_nodes.ravel()])
    ts = t_start_s + x_all
    # positions only where the trajectory can skip its velocities (per element the same doubles)
    position = getattr(trajectory, "position", None)
    r = position(ts) if position is not None else trajectory.state(ts)[0]
    n_ts = true_direction_at(pulsar, ts)
    delay = true_ssb_delay_s(r, sun_position(ts), n_ts, dist)
    if extra_transfer_s is not None:        # e.g. minus Jupiter's Shapiro delay (truth mismatch)
        delay = delay + extra_transfer_s(r, ts, n_ts)
    cyc, frac = truth_phase.phase(t_start + (x_all + delay))
    cyc = np.asarray(cyc, dtype=np.int64)
    frac = np.asarray(frac, dtype=np.float64)
    rel = (cyc - cyc[0]).astype(np.float64) + (frac - frac[0])   # phase since dwell start
    ph_edges = rel[: n_seg + 1]
    ph_nodes = rel[n_seg + 1:].reshape(n_seg, k)

    # Source photons: per segment, phases uniform over the segment's phase span, within-pulse
    # phase from the template; invert phase -> x with a series of x(phase) + one Newton step on
    # the forward series.
    icdf = inverse_cdf(pulsar.profile)
    base = frac[0]
    # The series of every segment at once: forward phase(u) - p0 on u in [-1, 1] (interpolation
    # at the Chebyshev nodes, a fixed linear map) and the inverse x(phase) through the same
    # points (one k x k solve per segment, batched).
    cheb_ns = np.polynomial.chebyshev
    fwd_all = (ph_nodes - ph_edges[:-1, None]) @ _nodes_to_cheb(degree).T
    dfwd_all = cheb_ns.chebder(fwd_all, axis=1) * (2.0 / seg)
    span = ph_edges[1:] - ph_edges[:-1]
    w_nodes = 2.0 * (ph_nodes - ph_edges[:-1, None]) / span[:, None] - 1.0
    inv_all = np.linalg.solve(cheb_ns.chebvander(w_nodes, degree), x_nodes[:, :, None])[:, :, 0]
    # craft TDB -> proper time -> clock reading, per segment (integer ns, exact in the large
    # parts): reading = 1e9 (t_start - t0) + 1e9 (x - [D(x) - D(0)] - D(0) + b(tau)),
    # D = TDB - tau of the true trajectory (quadratic through each segment's ends and middle).
    d_sec, d_frac = t_start.diff_parts(t0)                # t_start - t0
    d_sec, d_frac = int(d_sec), float(d_frac)
    x_fine = np.linspace(0.0, duration_s, 2 * n_seg + 1)
    d_fine = trajectory.tdb_minus_tau_s(t_start_s + x_fine)      # x_fine[0] = 0: D(0) first
    big = float(d_fine[0])
    dmt = d_fine - big
    grid = SegmentGrid(n_seg=n_seg, seg=seg, duration_s=duration_s, ph_edges=ph_edges,
                       base=base, rate_src=rate_src, rate_bkg=rate_bkg, icdf=icdf,
                       inv_all=inv_all, fwd_all=fwd_all, dfwd_all=dfwd_all, dmt=dmt,
                       d_frac=d_frac, big=big, d_sec=d_sec, clock=clock,
                       res_ns=int(instrument.time_resolution_ns),
                       dead_ns=int(instrument.dead_time_ns))
    x, is_src, clk, n_dead = (events_per_segment if per_segment else events_batched)(rng, grid)
    events = np.empty(x.size, dtype=EVENT_DTYPE)
    events["clock_ns"] = clk
    # energies: power law of photon index 2 in 2-10 keV (inverse CDF of E^-2)
    u = rng.random(x.size, dtype=np.float32)
    u *= np.float32(0.5 - 0.1)
    np.subtract(np.float32(0.5), u, out=u)
    np.reciprocal(u, out=u)
    events["energy_kev"] = u
    events["flags"] = 0
    start_ns = d_sec * 1_000_000_000 + int(math.floor(
        ((d_frac - big) + float(clock.bias_s(d_sec + d_frac - big))) * 1e9))
    end_tau = d_sec + d_frac - big + duration_s - float(dmt[-1])
    end_ns = d_sec * 1_000_000_000 + int(math.ceil(
        ((d_frac - big) + duration_s - float(dmt[-1]) + float(clock.bias_s(end_tau))) * 1e9))
    return DwellTruth(events=events, is_source=is_src, t_start=t_start, duration_s=duration_s,
                      n_source=int(np.count_nonzero(is_src)),
                      n_background=int(is_src.size - np.count_nonzero(is_src)), n_dead=n_dead,
                      start_clock_ns=start_ns, end_clock_ns=end_ns,
                      extra={"x_tdb_s": x, "rate_src": rate_src, "rate_bkg": rate_bkg})
