"""Fuzz findings, OEM (benchmarks/fuzzing/oem.py): `read_oem` accepted a velocity that
disagrees with the positions' differences (it was checked only when the file was flown as the
truth), positions beyond 1000 AU, and raised DE421's range error without the file's name.

Expectations: kinematics (over a step the mean velocity (r1 - r0)/dt equals the mean of the end
velocities to dt^2/12 times the jerk, gravity's jerk at 1 AU ~1e-9 m/s^3: 1e-3 m/s for hourly
states, so a velocity scaled by 1.5 is 15 km/s off); no craft beyond 1000 AU; a refusal is one
FormatError line naming the file. The base is a circular 1 AU orbit sampled hourly (the
benchmark's base file), which must still be read.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.fuzzing import oem as fuzz_oem
from sim.formats import FormatError
from sim.formats.oem import read_oem


def _rows(text):
    lines = text.splitlines()
    data = [i for i, ln in enumerate(lines) if ln[:1].isdigit() and "T" in ln.split()[0]]
    return lines, data


def _edit(text, row, col, fn):
    lines, data = _rows(text)
    parts = lines[data[row]].split()
    parts[col] = fn(parts[col])
    lines[data[row]] = " ".join(parts)
    return "\n".join(lines) + "\n"


@pytest.fixture
def base(tmp_path):
    return fuzz_oem.base_text(tmp_path)


def test_the_base_trajectory_is_read(tmp_path, base):
    path = tmp_path / "a.oem"
    path.write_text(base)
    times, xv, _ = read_oem(path)
    assert len(xv) == fuzz_oem.N_STATES


@pytest.mark.parametrize("row,col,factor", [(5, 5, 1.5), (0, 4, -1.0), (23, 4, 1e-3),
                                            (10, 4, 1.01)])
def test_a_velocity_that_disagrees_with_the_positions_is_refused(tmp_path, base, row, col,
                                                                 factor):
    path = tmp_path / "v.oem"
    text = _edit(base, row, col, lambda s: repr(float(s) * factor))
    if text == base:
        pytest.skip("the component is zero")
    path.write_text(text)
    with pytest.raises(FormatError, match=str(path)) as err:
        read_oem(path)
    assert "\n" not in str(err.value)


def test_a_position_beyond_1000_au_is_refused(tmp_path, base):
    path = tmp_path / "r.oem"
    path.write_text(_edit(base, 3, 1, lambda s: repr(float(s) * 1e4)))
    with pytest.raises(FormatError, match=str(path)):
        read_oem(path)


def test_an_epoch_outside_de421_is_one_line_naming_the_file(tmp_path, base):
    path = tmp_path / "t.oem"
    path.write_text(_edit(base, 23, 0, lambda s: "9999-12-31T23:59:59"))
    with pytest.raises(FormatError, match=str(path)):
        read_oem(path)


def test_random_states_are_read_without_the_dynamics(tmp_path):
    from ephemeris.timescales import MissionTime
    from sim.formats.oem import write_oem_states
    rng = np.random.default_rng(0)
    xv = np.hstack([rng.normal(0, 1.5e11, (8, 3)), rng.normal(0, 3e4, (8, 3))])
    path = tmp_path / "rand.oem"
    write_oem_states(path, MissionTime.from_seconds(8.47e8 + np.arange(8) * 3600.0), xv)
    with pytest.raises(FormatError):
        read_oem(path)
    assert len(read_oem(path, check_dynamics=False)[1]) == 8
