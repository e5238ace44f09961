"""Fuzz findings, `xnav phases` (benchmarks/fuzzing/phases.py):

- an event file whose PULSE_PHASE column was stored in another FITS type (J, E, a vector) had
  the phases cast into it silently: 0.80 in a J column read 0 (PINT's photonphase does the
  same); now a column of another type is replaced by a D (K for ABS_PHASE) column;
- a par without TZRMJD was phased from PEPOCH and written as the absolute phase; PINT's
  photonphase refuses such a model ("Model missing AbsPhase component"), now so do we, by name.

References: PINT's phases of the same photons (`benchmarks.fuzzing.pint_photons`: astropy's
reading of the header, PINT's barycentric TOAs and `model.phase(abs_phase=True)`), PINT's model
of the truncated par (no AbsPhase component), astropy's reading of the written file.
"""

from __future__ import annotations

import numpy as np
import pytest
from astropy.io import fits

from sim.cli import main

pytest.importorskip("pint")

from benchmarks.fuzzing import phases as fuzz_phases  # noqa: E402
from benchmarks.fuzzing import pint_photons as pp  # noqa: E402
from benchmarks.fuzzing.fitsmut import astropy_times, hdul_from_bytes  # noqa: E402
from benchmarks.fuzzing.outcomes import Tally  # noqa: E402


@pytest.fixture(scope="module")
def cut():
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    return pp.nicer_cut(60)


def _with_phase_column(raw: bytes, path, fmt: str):
    h = hdul_from_bytes(raw)
    ev = h["EVENTS"]
    n = len(ev.data)
    cols = [c for c in ev.columns if c.name != "PULSE_PHASE"]
    cols.insert(2, fits.Column(name="PULSE_PHASE", format=fmt,
                               array=np.zeros((n, 2) if fmt == "2D" else n)))
    h["EVENTS"] = fits.BinTableHDU.from_columns(cols, header=ev.header, name="EVENTS")
    h.writeto(path)
    return path


@pytest.mark.parametrize("fmt", ["J", "E", "2D", "I"])
def test_a_phase_column_of_another_type_is_replaced_not_cast(tmp_path, capsys, cut, fmt):
    src = _with_phase_column(cut, tmp_path / "in.fits", fmt)
    out = tmp_path / "out.fits"
    assert main(["phases", "--events", str(src), "--par", str(pp.NICER_PAR), "--out", str(out),
                 "--absphase"]) == 0
    with fits.open(out) as h, fits.open(src) as s:
        table = h["EVENTS"]
        assert table.columns["PULSE_PHASE"].format == "D"
        ours = np.asarray(table.data["PULSE_PHASE"], float)
        for name in s["EVENTS"].columns.names:          # every other column kept as it was
            if name != "PULSE_PHASE":
                assert np.asarray(table.data[name]).tobytes() == \
                    np.asarray(s["EVENTS"].data[name]).tobytes()
        times = astropy_times(s["EVENTS"], s[0], "TIME")
    k, f = pp.pint_phases(pp.pint_model_of(pp.par_text()), times)
    assert np.max(np.abs(pp.wrapped(ours - f))) < pp.PHASE_TOL_CYCLES


def test_a_par_without_tzr_is_refused_as_pint_refuses_it(tmp_path, capsys, cut):
    text = "\n".join(ln for ln in pp.par_text().splitlines() if not ln.startswith("TZR")) + "\n"
    par = tmp_path / "no_tzr.par"
    par.write_text(text)
    assert "AbsPhase" not in pp.pint_model_of(text).components      # PINT: no absolute phase
    src = tmp_path / "in.fits"
    src.write_bytes(cut)
    assert main(["phases", "--events", str(src), "--par", str(par), "--out",
                 str(tmp_path / "o.fits")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert str(par) in err[-1] and "TZRMJD" in err[-1]
    assert not (tmp_path / "o.fits").exists()


def test_the_oracle_sees_a_cast_phase(tmp_path, capsys, cut):
    """The old writer's output (phases cast into a J column) is silently wrong by the oracle."""
    src = tmp_path / "in.fits"
    src.write_bytes(cut)
    out = tmp_path / "out.fits"
    assert main(["phases", "--events", str(src), "--par", str(pp.NICER_PAR), "--out", str(out),
                 "--json"]) == 0
    import json

    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    ref = fuzz_phases.Reference(cut, pint_max=4)
    why, got = fuzz_phases.output_wrong(cut, out, summary, False)
    assert why == ""
    assert fuzz_phases.phase_wrong(ref, cut, pp.par_text(), *got, Tally()) == ""
    phased, ph, _ = got
    cast = np.floor(ph)                                # what a J column kept of them
    assert "PINT" in fuzz_phases.phase_wrong(ref, cut, pp.par_text(), phased, cast, None, Tally())


def test_an_event_outside_the_orbit_names_both_files(tmp_path, capsys):
    """A Fermi event time moved outside its FT2's span was refused naming the orbit file
    alone, though the event file was the one changed; now both (either may be wrong).
    Reference: astropy's reading of the FT2's START/STOP span."""
    from benchmarks.fuzzing import phases_fermi as pf

    h = hdul_from_bytes(pf.base_ft1())
    h["EVENTS"].data["TIME"][1] = 4.0e8
    ft1 = tmp_path / "ft1.fits"
    h.writeto(ft1)
    with fits.open(pf.FT2) as o:
        assert 4.0e8 < o["SC_DATA"].data["START"].min()          # outside the orbit's span
    assert main(["phases", "--events", str(ft1), "--par", str(pf.PAR), "--orbit", str(pf.FT2),
                 "--out", str(tmp_path / "o.fits")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert str(ft1) in err[-1] and str(pf.FT2) in err[-1] and "event 1" in err[-1]
