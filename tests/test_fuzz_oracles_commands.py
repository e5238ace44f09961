"""The oracles of the fuzz classes of the later commands (benchmarks/fuzzing/oem_segments.py,
template.py, truth_oem.py) see a wrong answer; `phases` and `compare` are checked so in
tests/test_fuzz_findings_phases.py and _compare.py.

References: the `oem` package's reading of the same multi-segment file (for the hand parse),
phases drawn around an injected peak (for the template formulas), the scenario's initial state
rotated by hand (for the truth OEM's first state).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.fuzzing import oem_segments, template, truth_oem
from benchmarks.fuzzing.outcomes import Tally


@pytest.fixture(scope="module")
def segments(tmp_path_factory):
    d = tmp_path_factory.mktemp("seg")
    text = oem_segments.base_text(d)
    path = d / "base.oem"
    path.write_text(text)
    return path, text


def test_the_hand_parse_reads_what_the_oem_package_reads(segments):
    from oem import OrbitEphemerisMessage

    path, text = segments
    hand = oem_segments.hand_parse(text)
    lib = list(OrbitEphemerisMessage.open(str(path)).segments)
    assert len(hand) == len(lib) == oem_segments.N_ARCS
    for (meta, epochs, states), seg in zip(hand, lib):
        want = np.array([np.concatenate([s.position, s.velocity]) for s in seg.states])
        assert np.array_equal(states, want)
        assert meta["CENTER_NAME"] == seg.metadata["CENTER_NAME"]
        assert len(epochs) == len(want)


def test_the_segment_oracle_passes_the_base_and_sees_a_dropped_segment(segments):
    from sim.formats.oem import read_oem_segments
    from sim.truth.oem_trajectory import load_oem_trajectory

    path, text = segments
    traj, ours = load_oem_trajectory(path), read_oem_segments(path)
    assert oem_segments.accepted_wrong(path, text, traj, ours, Tally()) == ""
    assert "segments read" in oem_segments.accepted_wrong(path, text, traj, ours[:-1], Tally())
    # a flyer that answers the earlier arc at a boundary (the burn not applied there)
    first = load_oem_trajectory(path)
    t_b = float(ours[1][0].to_seconds()[0])
    state = first.state

    def earlier(t_s):
        r, v = state(t_s)
        t = np.atleast_1d(t_s)
        v = np.where(np.isclose(t, t_b)[:, None], v - (ours[1][1][0, 3:] - ours[0][1][-1, 3:]), v)
        return r, v

    first.state = earlier
    assert "velocity" in oem_segments.flown_wrong(first, ours)


def test_the_template_formulas_put_the_peak_where_the_phases_were_injected():
    rng = np.random.default_rng(5)
    peak = 0.3
    phases = np.mod(peak + 0.02 * rng.standard_normal(20000), 1.0)
    c, m, _ = template.expected_template(phases, None, 20)
    assert m > 3                                # a narrow pulse carries several harmonics
    grid = np.arange(template.GRID) / template.GRID
    found = grid[int(np.argmax(template.density(c, grid)))]
    assert abs(found - peak) < 0.005
    # uniform phases carry no pulse: the H-test keeps one harmonic of small amplitude
    c0, m0, _ = template.expected_template(rng.random(20000), None, 20)
    assert np.all(np.abs(c0) < 0.05)


def test_the_truth_oem_oracle_passes_a_run_and_sees_a_moved_start(tmp_path):
    from sim.cli import main

    out, path = tmp_path / "out", tmp_path / "truth.oem"
    assert main(["run", "short_consistency", "--days", "0.3", "--out", str(out), "--no-plots",
                 "--quiet", "--truth-oem", str(path)]) == 0
    assert truth_oem.truth_wrong(path, out) == ""
    lines = path.read_text().splitlines()
    i = next(i for i, ln in enumerate(lines) if ln[:2] == "20")
    parts = lines[i].split()
    parts[5] = f"{float(parts[5]) + 1e-6:.14e}"          # vy + 1 mm/s at the start
    lines[i] = " ".join(parts)
    path.write_text("\n".join(lines) + "\n")
    assert "start" in truth_oem.truth_wrong(path, out)


def test_the_phase_oracle_places_geocentric_times(tmp_path, capsys):
    """TIMEREF GEOCENTRIC: PINT at the geocentre (with the par's planetary Shapiro delays) and
    `xnav phases` agree to the oracle's 1e-5 cycles; without the planets they differ by 30 ns
    (so the oracle's PINT must carry them)."""
    pytest.importorskip("pint")
    from benchmarks.fuzzing import pint_photons as pp
    from benchmarks.fuzzing.fitsmut import astropy_times, hdul_from_bytes, to_bytes
    from sim.cli import main
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    h = hdul_from_bytes(pp.nicer_cut(40))
    h["EVENTS"].header["TIMEREF"] = "GEOCENTRIC"
    src, out = tmp_path / "geo.fits", tmp_path / "out.fits"
    src.write_bytes(to_bytes(h))
    assert main(["phases", "--events", str(src), "--par", str(pp.NICER_PAR), "--out",
                 str(out)]) == 0
    from astropy.io import fits

    ours = fits.getdata(out, "EVENTS")["PULSE_PHASE"]
    _, f = pp.pint_phases(pp.pint_model_of(pp.par_text()),
                          astropy_times(h["EVENTS"], h[0], "TIME"), obs="geocenter")
    assert np.max(np.abs(pp.wrapped(ours - f))) < pp.PHASE_TOL_CYCLES


def test_the_fermi_phase_oracle_reads_the_mutated_orbit(tmp_path, capsys):
    """PINT reads the FT2 it is given: the craft moved by 0.1 % of its geocentric radius (~7 km,
    23 us of light time, several of J0030's cycles) moves PINT's phases, and `xnav phases` with
    the same moved orbit agrees with PINT's reading of it, not of the original."""
    pytest.importorskip("pint")
    from astropy.io import fits

    from benchmarks.fuzzing import phases_fermi as pf
    from benchmarks.fuzzing import pint_photons as pp
    from sim.cli import main
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    ft1, ft2, moved = tmp_path / "ft1.fits", tmp_path / "ft2.fits", tmp_path / "moved.fits"
    ft1.write_bytes(pf.base_ft1())
    ft2.write_bytes(pf.FT2.read_bytes())
    with fits.open(pf.FT2) as h:
        h["SC_DATA"].data["SC_POSITION"] *= 1.001
        h.writeto(moved)
    _, f_base = pf.pint_fermi_phases(ft1, ft2)
    _, f_moved = pf.pint_fermi_phases(ft1, moved)
    assert np.max(np.abs(pp.wrapped(f_moved - f_base))) > 100 * pp.PHASE_TOL_CYCLES
    out = tmp_path / "out.fits"
    assert main(["phases", "--events", str(ft1), "--par", str(pf.PAR), "--orbit", str(moved),
                 "--out", str(out)]) == 0
    with fits.open(out) as h:
        t = np.asarray(h["EVENTS"].data["TIME"], float)
        ours = np.asarray(h["EVENTS"].data["PULSE_PHASE"], float)[np.argsort(t, kind="stable")]
    assert np.max(np.abs(pp.wrapped(ours - f_moved))) < pp.PHASE_TOL_CYCLES
