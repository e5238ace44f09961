"""ELL1H with H3 alone (no H4, no STIGMA) against PINT: the SSB phase agrees to 1 ns.

With H3 only, the orthometric Shapiro delay is its third harmonic alone (Freire & Wex 2010);
PINT (independent implementation) evaluates the same probe,
tests/data/par_probes/ell1h_h3.par, over its span. The method is benchmarks/parfiles.py's, as
in tests/test_par_corpus.py, whose fast tier has the STIGMA probe but not this one.
"""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("pint")

_spec = importlib.util.spec_from_file_location(
    "bench_parfiles", Path(__file__).resolve().parents[1] / "benchmarks" / "parfiles.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_ell1h_h3_only_agrees_with_pint():
    rec = bench.evaluate_file(bench.PROBE_DIR / "ell1h_h3.par", n_epochs=40, effects=False)
    assert rec["status"] == "agree", rec
    assert rec["max_phase_error_ns"] <= 1.0 and rec["max_astrometry_error_ns"] <= 1.0, rec
