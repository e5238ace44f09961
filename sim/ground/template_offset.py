"""The zero point of a finite TOA template against the generating profile.

A template t estimated from finite ground counts is not the generating profile p: besides its
shape it carries a small phase offset. The flight's ML estimator (`flightnav.toa`) fits
lambda(phi) ~ (1 - a) + a t(phi - theta) to the dwell's photons; on infinitely many photons
of the true profile it converges to the theta maximising the expected log-likelihood

    L(theta, a) = integral q(phi) log[(1 - a) + a t(phi - theta)] dphi,
    q = b + (1 - b) p   (b: the dwell's unpulsed share of the photons),

maximised over the pulsed fraction a in [0, a_max] as the flight does; theta > 0 means the
template makes every pulse look late by theta / F0. That theta is `delta` here, computed from
the integral alone (a fine phase grid, a coarse search by FFT correlation, then scipy's bounded
scalar minimiser), not with the flight estimator. For the exact profile (t = p) it is 0 at any
b; for b = 0 and a = 1 it is the plain argmax of E_p[log t(phi - delta)].

The ground measures its own TOAs with the template it uploads, so its timing model's absolute
phase is defined against that template: `run_template_offsets` gives each pulsar's delta,
and `sim.ground.uplinks` puts it into every upload (model phase = true phase - delta). The ground's
TOAs are taken to come from X-ray data like the flight's, at the flight dwells' unpulsed share
b (instrument background + the pulsar's unpulsed flux; b = 0.42-0.82 for the default pulsars).
b matters for a broad pulse whose template has few harmonics: for J0437-4715 (3 kept) delta at
b = 0.42 differs from the b = 0 one by 0.2-0.6 us at 2e5 counts and about 3 us at 2e4 (seeds
1-3 of the default cruise; delta itself 0.07-2.9 us and 6-17 us).
"""

from __future__ import annotations

import sys

import numpy as np
import scipy
from scipy.optimize import minimize_scalar

from sim.ground.templates import CACHE_FORMAT, code_key, profile_key, run_ground_templates
from sim.truth.disk_cache import announce_build, cache_root, digest, source_digest, write_atomic

# integration nodes per template sample: the flight's template is linear between samples
NODES_PER_SAMPLE = 16
# the fine search's half-width about the coarse maximum (nodes): the coarse a grid's step
# moves the coarse theta by far less
COARSE_BRACKET_NODES = 32


def template_function(samples):
    """The template the flight evaluates from point samples at k/n: the periodic linear
    interpolant (`flightnav.pulse_template.PulseTemplate` with n_table = n), mean 1."""
    s = np.asarray(samples, dtype=np.float64)
    s = s / np.mean(s)
    grid = np.arange(s.size) / s.size

    def f(phase):
        return np.interp(np.asarray(phase, dtype=np.float64) % 1.0, grid, s, period=1.0)

    return f


def phase_offset_cycles(template, profile_pdf, unpulsed_share: float = 0.0,
                        n_nodes: int = 4096 * NODES_PER_SAMPLE) -> float:
    """delta (cycles, in [-0.5, 0.5)): the theta of the maximum of L(theta, a) (module
    docstring) for photons drawn from `profile_pdf` plus an `unpulsed_share` of uniform ones.

    template, profile_pdf : callables of phase (cycles), periodic with period 1; the profile
    need not be normalised (it is, here). Substituting x = phi - theta, L is the mean over
    nodes x of q(x + theta) log lambda_a(x): the template is sampled once, the profile at
    shifted nodes. Coarse: for each a of a grid, L on every node shift by one FFT correlation;
    fine: scipy's bounded minimiser on -max_a L(theta, a) around the coarse maximum.
    """
    b = float(unpulsed_share)
    if not 0.0 <= b < 1.0:
        raise ValueError(f"template offset: unpulsed_share must be in [0, 1), got {b!r}")
    x = (np.arange(n_nodes) + 0.5) / n_nodes
    t = np.asarray(template(x), dtype=np.float64)
    t = np.maximum(t / np.mean(t), 1e-12)
    p_norm = float(np.mean(profile_pdf(x)))
    a_max = 0.999 / (1.0 - np.min(t)) if np.min(t) < 1.0 else 0.999   # lambda > 0, as the flight

    def q(theta):
        return b + (1.0 - b) * np.asarray(profile_pdf(x + theta), dtype=np.float64) / p_norm

    def neg_profile_loglike(theta):
        qx = q(theta)
        res = minimize_scalar(lambda a: -float(np.mean(qx * np.log1p(a * (t - 1.0)))),
                              bounds=(0.0, a_max), method="bounded", options={"xatol": 1e-9})
        return float(res.fun)

    spec_q = np.fft.rfft(q(0.0))
    best = (-np.inf, 0)
    for a in np.linspace(0.05, 1.0, 20) * a_max:
        # corr[j] = sum_x q(x + j/n) log lambda_a(x)
        corr = np.fft.irfft(np.conj(np.fft.rfft(np.log1p(a * (t - 1.0)))) * spec_q, n_nodes)
        j = int(np.argmax(corr))
        if corr[j] > best[0]:
            best = (float(corr[j]), j)
    step = 1.0 / n_nodes
    centre = best[1] * step
    half = COARSE_BRACKET_NODES * step
    res = minimize_scalar(neg_profile_loglike, bounds=(centre - half, centre + half),
                          method="bounded", options={"xatol": 1e-10})
    if abs(res.x - centre) > 0.99 * half:
        raise RuntimeError(f"template offset: maximum at the edge of its bracket "
                           f"({res.x:.6f} vs {centre:.6f} +- {half:.6f} cycles)")
    return float((res.x + 0.5) % 1.0 - 0.5)


def unpulsed_share(world, name: str) -> float:
    """The share of a dwell's photons on `name` that are not pulsed: instrument and extra
    background plus the pulsar's unpulsed flux (the rates of `sim.truth.instrument.generate_dwell`)."""
    x = world.xray[name]
    src = x["flux_ph_cm2_s"] * x["pulsed_fraction"]
    bkg = (world.instrument.background_ph_cm2_s() + world.extra_background_ph_cm2_s
           + x["flux_ph_cm2_s"] * (1.0 - x["pulsed_fraction"]))
    return float(bkg / (src + bkg))


def run_template_offsets(ground, world, use_cache: bool = True) -> dict:
    """{pulsar: delta (cycles)} of the run's ground templates at the flight dwells' unpulsed
    share; {} at template_counts = 0 (the flight uses the profiles: nothing to absorb).
    Deterministic (the template, the profile and the share alone): kept on disk like the
    ground templates (`sim.truth.disk_cache`, key: those, this code, numpy's and scipy's
    versions). `ground`: a `sim.ground.spec.GroundSpec`."""
    templates = run_ground_templates(ground, world, use_cache)
    if templates is None:
        return {}
    out = {}
    for name, tmpl in templates.items():
        profile = world.pulsars[name].profile
        share = unpulsed_share(world, name)
        path = None
        if use_cache:
            key = digest(CACHE_FORMAT, np.ascontiguousarray(tmpl.samples).tobytes(),
                         profile_key(profile), share, NODES_PER_SAMPLE, COARSE_BRACKET_NODES,
                         scipy.__version__, code_key(), source_digest(sys.modules[__name__]))
            path = cache_root() / "ground_templates" / f"offset_{key}.txt"
            if path.is_file():
                out[name] = float.fromhex(path.read_text().strip())
                continue
            announce_build(f"fitting the phase offset of {name}'s ground template", path.parent)
        out[name] = phase_offset_cycles(template_function(tmpl.samples),
                                        lambda x, prof=profile: prof.evaluate(x, exact=True),
                                        share)
        if path is not None:
            write_atomic(path, (out[name].hex() + "\n").encode())
    return out
