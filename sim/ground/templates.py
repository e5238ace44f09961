"""Flight TOA templates earned from finite ground data.

The ground folds `n_counts` photons of a pulsar (pulsed photons drawn from the generating profile
- an exact von Mises mixture draw - plus `n_background` uniform ones), estimates the Fourier
coefficients of the pulsed profile from the events (c_k = mean exp(-2 pi i k phi), divided by
the pulsed share, the background count being known from off-source data), and keeps harmonic k
only if its Rayleigh power 2 N |c_k|^2 exceeds `z_threshold`. The power of a harmonic the
profile does not have is chi-square with 2 dof, P(> z) = e^(-z/2); the default threshold holds
the chance that ANY of the N_HARMONICS_MAX harmonics passes on noise alone to
FAMILY_FALSE_ALARM (z = 2 ln(256 / 1e-3) = 24.9). A per-harmonic e^-8 (z = 16) let one noise
harmonic through in about 8 % of templates; a spurious high harmonic is a sharp ripple whose
slope the flight's Fisher sigma believes (J0437-4715, 1e6 counts: TOA sigma 2.2x too small, NIS
3.7 on that pulsar for a whole cruise). The template is 1 + 2 Re sum_k c_k e^{2 pi i k phi},
clipped at a small positive floor and renormalised: a smoothed, finite-statistics estimate, not
the generating profile.
"""

from __future__ import annotations

import io
import sys
from dataclasses import dataclass

import numpy as np

from flightnav.toa import PulseTemplate
from sim.truth.disk_cache import announce_build, cache_root, digest, source_digest, write_atomic
from sim.truth.seeds import stream

N_HARMONICS_MAX = 256
FAMILY_FALSE_ALARM = 1e-3
Z_THRESHOLD = 2.0 * np.log(N_HARMONICS_MAX / FAMILY_FALSE_ALARM)
N_SAMPLES = 4096
FOLD_BINS = 65536


def draw_profile_phases(profile, n: int, rng) -> np.ndarray:
    """n pulse phases in [0, 1) drawn exactly from a `PulseProfile` (von Mises mixture +
    constant share)."""
    weights = np.array([c.weight for c in profile.components] + [profile.constant])
    pick = rng.choice(len(weights), size=n, p=weights / weights.sum())
    out = rng.random(n)                                   # the constant share: uniform
    for j, comp in enumerate(profile.components):
        m = pick == j
        out[m] = comp.centre + rng.vonmises(0.0, comp.kappa, int(m.sum())) / (2 * np.pi)
    return out % 1.0


@dataclass
class GroundTemplate:
    samples: np.ndarray          # f at k / N_SAMPLES, mean 1
    harmonics: np.ndarray        # complex c_k kept (0 where dropped), k = 1..N_HARMONICS_MAX
    n_kept: int
    n_counts: int
    n_background: int

    def evaluate(self, phase):
        k = np.arange(1, len(self.harmonics) + 1)
        p = np.asarray(phase, dtype=np.float64)[..., None]
        return 1.0 + 2.0 * np.real(np.sum(self.harmonics * np.exp(2j * np.pi * k * p), axis=-1))

    def to_pulse_template(self, n_table: int = 4096):
        """The flight `flightnav.toa.PulseTemplate`."""
        return PulseTemplate(self.samples, n_table=n_table)


def template_from_phases(phases, n_background: int = 0, z_threshold: float = Z_THRESHOLD,
                         n_harmonics: int = N_HARMONICS_MAX) -> GroundTemplate:
    """Template from folded ground photon phases (cycles), n_background of them unpulsed."""
    ph = np.asarray(phases, dtype=np.float64)
    n = ph.size
    n_src = n - n_background
    if n_src <= 0:
        raise ValueError(f"ground template: {n} counts with {n_background} background: no source")
    k = np.arange(1, n_harmonics + 1)
    # Fold into FOLD_BINS bins and FFT; undo the bins' sinc window and centre offset (exact to
    # rounding for k << FOLD_BINS: the folded counts are the sufficient statistic here).
    counts, _ = np.histogram(ph % 1.0, bins=FOLD_BINS, range=(0.0, 1.0))
    spec = np.fft.rfft(counts)[1:n_harmonics + 1] / n
    c = spec * np.exp(-1j * np.pi * k / FOLD_BINS) / np.sinc(k / FOLD_BINS)
    power = 2.0 * n * np.abs(c) ** 2
    keep = power > z_threshold
    harm = np.where(keep, c * (n / n_src), 0.0)
    grid = np.arange(N_SAMPLES) / N_SAMPLES
    tmpl = GroundTemplate(np.empty(0), harm, int(keep.sum()), n, n_background)
    f = tmpl.evaluate(grid)
    f = np.maximum(f, 1e-6)
    tmpl.samples = f / np.mean(f)
    return tmpl


def ground_template(profile, n_counts: int, rng, background_share: float = 0.0,
                    z_threshold: float = Z_THRESHOLD) -> GroundTemplate:
    """Fold `n_counts` ground photons (a share `background_share` unpulsed) and build the
    template."""
    n_bkg = int(round(n_counts * background_share))
    phases = np.concatenate([draw_profile_phases(profile, n_counts - n_bkg, rng),
                             rng.random(n_bkg)])
    return template_from_phases(phases, n_bkg, z_threshold)


def run_ground_templates(ground, world, use_cache: bool = True) -> dict | None:
    """{pulsar: GroundTemplate} the ground folds from `ground.template_counts` photons of each
    pulsar's true profile, one child of the "ground_templates" stream per pulsar in schedule
    order; None at 0 counts (the flight uses the profiles). The one place they are drawn: the
    flight's load (`sim.ground.flight_load`) and the ground's uploads (`sim.ground.template_offset`)
    both call it, so both see the same templates; drawn once per world (`World.template_cache`,
    about 1 s for three pulsars at 1e6 counts) and, being a function of the seed, the counts and
    the profiles alone, kept on disk like the PINT tables (`sim.truth.disk_cache`, key: all
    of those, this code and numpy's version). `ground`: a `sim.ground.spec.GroundSpec`."""
    n_counts = ground.template_counts
    if n_counts <= 0:
        return None
    names = tuple(ground.pulsars)
    key = (ground.seed, n_counts, names)
    if key not in world.template_cache:
        profiles = [world.pulsars[name].profile for name in names]
        world.template_cache[key] = _stored_templates(ground.seed, n_counts, names, profiles,
                                                      use_cache)
    return world.template_cache[key]


CACHE_FORMAT = 1
_FIELDS = ("samples", "harmonics", "n_kept", "n_counts", "n_background")


def profile_key(profile) -> tuple:
    """What a profile's draws and values depend on (floats by repr in the cache keys)."""
    return (tuple((c.centre, c.fwhm, c.weight) for c in profile.components), profile.constant)


def code_key() -> str:
    """The code that draws, folds and evaluates the templates, and numpy's version."""
    import ephemeris.profiles
    import sim.truth.seeds

    return digest(np.__version__, source_digest(sys.modules[__name__], ephemeris.profiles,
                                                sim.truth.seeds))


def _draw_templates(seed: int, n_counts: int, names, profiles) -> dict:
    rngs = stream(seed, "ground_templates").spawn(len(names))
    return {name: ground_template(profile, n_counts, rng)
            for name, profile, rng in zip(names, profiles, rngs)}


def _stored_templates(seed: int, n_counts: int, names, profiles, use_cache: bool) -> dict:
    if not use_cache:
        return _draw_templates(seed, n_counts, names, profiles)
    key = digest(CACHE_FORMAT, seed, n_counts, names, [profile_key(p) for p in profiles],
                 N_HARMONICS_MAX, Z_THRESHOLD, N_SAMPLES, FOLD_BINS, code_key())
    path = cache_root() / "ground_templates" / f"templates_{key}.npz"
    if path.is_file():
        with np.load(path) as data:
            return {name: GroundTemplate(*(data[f"{i}_{f}"] if f in ("samples", "harmonics")
                                           else int(data[f"{i}_{f}"]) for f in _FIELDS))
                    for i, name in enumerate(names)}
    announce_build(f"drawing the ground's templates of {', '.join(names)}", path.parent)
    out = _draw_templates(seed, n_counts, names, profiles)
    buf = io.BytesIO()
    np.savez(buf, **{f"{i}_{f}": getattr(out[name], f) for i, name in enumerate(names)
                     for f in _FIELDS})
    write_atomic(path, buf.getvalue())
    return out
