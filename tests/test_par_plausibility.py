"""Plausibility limits of the .par reader and the phase guard of the timing model: the values the
fuzz benchmark found accepted with a NaN phase, an overflowed cycle count or a traceback are
refused with a ParFileError naming the field; the real files still load; accepted edge values
time as PINT times them."""

import re
from pathlib import Path

import numpy as np
import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel

ROOT = Path(__file__).resolve().parents[1]
PROBES = ROOT / "tests/data/par_probes"
CATALOGUE = ROOT / "ephemeris/data/pulsars"


def _edit(name: str, key: str, value: str) -> str:
    """A probe's text with the line of `key` replaced (or added) as `key value`."""
    text = (PROBES / name).read_text() if (PROBES / name).exists() else (CATALOGUE / name).read_text()
    lines = text.splitlines()
    hits = [i for i, ln in enumerate(lines) if ln.split()[:1] == [key]]
    if hits:
        lines[hits[0]] = f"{key} {value}"
    else:
        lines.append(f"{key} {value}")
    return "\n".join(lines) + "\n"


def _model(text: str):
    return TimingModel(ParFile.parse(text, source="edited.par"))


# (file, key, value, field the refusal must name: None where the phase guard refuses)
REFUSED = [
    ("ell1h_h4.par", "EPS1", "1e300", "EPS1"),
    ("ell1_epsdot.par", "EPS2", "-1e300", "EPS2"),
    ("bt.par", "PB", "1e-300", "PB"),
    ("bt.par", "A1", "-1e300", "A1"),
    ("bt.par", "A1", "1e10", "A1"),
    ("bt.par", "GAMMA", "1e10", "GAMMA"),
    ("ell1h_stigma.par", "STIGMA", "1e300", "STIGMA"),
    ("ell1h_stigma.par", "STIGMA", "1e-300", "STIGMA"),      # implied M2 = H3 / (T_sun s^3)
    ("ell1h_h4.par", "H3", "-1e-300", "H3"),
    ("ell1h_h4.par", "H3", "1e-300", "H4"),                  # H4/H3 = stigma >= 1
    ("ell1h_h4.par", "NHARMS", "1e300", "NHARMS"),
    ("ell1h_h4.par", "NHARMS", "1e8", "NHARMS"),
    ("ell1h_h4.par", "NHARMS", "7.5", "NHARMS"),
    ("glitches.par", "GLF0D_1", "-1e300", "GLF0D_1"),
    ("glitches.par", "GLF1_1", "-1", "GLF1_1"),
    ("glitches.par", "GLTD_1", "-3", "GLTD_1"),
    ("wave.par", "WAVE2", "1e-4 1e10", "WAVE2"),               # found at 110,000 inputs
    ("spin_f3_f12.par", "F4", "3.5", None),
    ("spin_f3_f12.par", "F2", "1e300", None),
]


@pytest.mark.parametrize("name,key,value,field", REFUSED)
def test_absurd_value_refused_naming_the_field(name, key, value, field):
    with pytest.raises(ParFileError) as info:
        _model(_edit(name, key, value))
    exc = info.value
    assert "\n" not in str(exc)
    assert exc.key == field
    if field is None:                       # the phase guard: says where and what
        assert re.search(r"not finite|beyond 2\^53", str(exc))


def test_guard_refuses_a_phase_overflow_outside_the_limits_of_single_keys():
    # F3 alone, no per-key limit: 1e-17 Hz/s^3 gives F3 dt^4 / 24 ~ 1e16 cycles by 2032
    with pytest.raises(ParFileError, match="beyond 2\\^53"):
        _model(_edit("spin_f3_f12.par", "F3", "1e-17"))


def test_ell1_eccentricity_from_both_eps_below_one():
    text = _edit("ell1h_h3.par", "EPS1", "0.8")
    assert _model(text).binary is not None                   # e = 0.8: a bound orbit
    text = text.replace("\nEPS2 ", "\nEPS2_OLD ").replace("EPS2_OLD", "#")
    with pytest.raises(ParFileError, match="sqrt\\(EPS1") as info:
        _model(text + "EPS2 0.7\n")
    assert info.value.key == "EPS1"


def test_guard_span_uses_start_finish_and_ignores_an_unreadable_one():
    model = _model((PROBES / "ell1h_stigma.par").read_text())
    mjd = model.guard_epochs_mjd()
    assert mjd.min() == pytest.approx(57500.0) and mjd.max() == pytest.approx(63232.0)
    model = _model(_edit("ell1h_stigma.par", "START", "nan"))   # bookkeeping: not refused
    assert model.guard_epochs_mjd().min() == pytest.approx(58000.0 - 20 * 365.25)


def _real_files():
    paths = sorted((ROOT / "ephemeris/data").rglob("*.par")) + sorted((ROOT / "sim/data").rglob("*.par"))
    paths += sorted((ROOT / "tests/data/real").glob("*.par"))
    paths += [p for p in sorted(PROBES.glob("*.par")) if "# expect: agree" in p.read_text()]
    return paths


@pytest.mark.parametrize("path", _real_files(), ids=lambda p: p.name)
def test_real_and_catalogue_files_still_read(path):
    par = ParFile.read(path)
    try:
        TimingModel(par)
    except ParFileError as exc:     # only the documented ground conversion (observatory TZR)
        assert "convert it on the ground" in str(exc), str(exc)


NEW_REASONS = re.compile(r"outside \[|is not an integer|above 0.01 F0|not below 1 \(a bound|"
                         r"model is unusable|implies a companion|H4/H3")


def test_pint_example_corpus_not_refused_by_a_plausibility_limit():
    pytest.importorskip("pint")
    from benchmarks import parfiles
    from sim.ground import par_pint
    par_pint.setup_pint_offline()
    files = parfiles.corpus_files()
    assert len(files) > 5
    for path in files:
        exc = parfiles.our_refusal(path)
        assert exc is None or not NEW_REASONS.search(str(exc)), f"{path.name}: {exc}"


# Accepted edge values (inside the limits, at their physical edges): PINT times them alike.
EDGES = [
    ("ell1h_h4.par", "NHARMS", "100"),
    ("bt.par", "A1", "1500"),                # B1259-63-sized orbit
    ("glitches.par", "GLTD_1", "1e4"),
]


@pytest.mark.parametrize("name,key,value", EDGES)
def test_accepted_edge_value_agrees_with_pint(name, key, value):
    pytest.importorskip("pint")
    from benchmarks.fuzzing.par import model_phase, pint_compare
    from sim.ground import par_pint
    par_pint.setup_pint_offline()
    text = _edit(name, key, value)
    k, f, _ = model_phase(text)
    assert np.all(np.isfinite(f))
    verdict, why = pint_compare(text, k, f)
    assert verdict == "agree", why
