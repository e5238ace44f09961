"""Real and probe .par files against PINT (independent implementation): each either agrees with
PINT's SSB phase and astrometric delay to <= 1 ns over its span, or is refused naming a key.

Corpus: every .par in PINT's package data (pint/data/examples, from the installed pint-pulsar);
probes: tests/data/par_probes (one per feature; see its README). The method is
benchmarks/parfiles.py's (barycentric TDB TOAs, absolute phase where a TZR reference exists)."""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("pint")

_spec = importlib.util.spec_from_file_location(
    "bench_parfiles", Path(__file__).resolve().parents[1] / "benchmarks" / "parfiles.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

FAST_PROBES = ("glitches.par", "wave.par", "ell1h_stigma.par", "bt.par", "tempo_units.par",
               "tzr_observatory.par", "refused_ddk_no_px.par", "ddk.par",
               "tcb_units.par")
FAST_CORPUS = ("waves.par", "J1614-2230_NANOGrav_12yv3.wb.gls.par")


def _check(rec):
    assert rec["status"] in ("agree", "refused"), rec
    if rec["status"] == "refused":
        assert rec["key"] and f"field {rec['key']}" in rec["message"] and "line" in rec["message"]
    else:
        assert rec["max_phase_error_ns"] <= 1.0 and rec["max_astrometry_error_ns"] <= 1.0, rec


@pytest.mark.parametrize("name", FAST_PROBES)
def test_probe_agrees_with_pint_or_is_refused_by_name(name):
    _check(bench.evaluate_file(bench.PROBE_DIR / name, n_epochs=40, effects=False))


@pytest.mark.parametrize("name", FAST_CORPUS)
def test_pint_example_agrees(name):
    path = next(p for p in bench.corpus_files() if p.name == name)
    rec = bench.evaluate_file(path, n_epochs=40, effects=False)
    assert rec["status"] == "agree" and rec["absolute_phase"], rec


@pytest.mark.slow
def test_whole_corpus_and_probes_none_silently_wrong():
    files = bench.corpus_files() + bench.probe_files()
    assert len(bench.corpus_files()) >= 10      # PINT's examples are there
    records = [bench.evaluate_file(p, n_epochs=100, effects=True) for p in files]
    for rec in records:
        _check(rec)
    summary = bench.summarise(records)
    assert summary["silently_wrong"] == 0 and summary["probe_failed"] == 0
    assert summary["unverified"] == 0
    # every 'agree' probe's feature matters: PINT moves by >= 1 us without it
    assert summary["min_probe_feature_effect_ns"] >= 1000.0
