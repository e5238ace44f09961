"""Hostile inputs, outputs: no output may overwrite, hold or sit inside an input, and a default
output folder stays in out/ whatever the scenario's name says.

Truth: the file system itself. Each case was a silent exit 0 before the check (the event file
replaced by a .tim, the scenario by a recording, outputs written outside out/); here the input's
bytes are compared before and after, and nothing may appear outside the output folder.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from sim.cli import main
from cli_errors import DATA, J0218_PAR, NICER, one_line_error

J0030_TEMPLATE = DATA / "templateJ0030.3gauss"
SCENARIOS = Path(__file__).parents[1] / "scenarios"


@pytest.fixture
def toa_inputs(tmp_path):
    ev, par, tpl = tmp_path / "ev.evt", tmp_path / "p.par", tmp_path / "t.3gauss"
    shutil.copy(NICER, ev)
    shutil.copy(J0218_PAR, par)
    shutil.copy(J0030_TEMPLATE, tpl)
    return ev, par, tpl


@pytest.mark.parametrize("which", ["events", "par", "template"])
def test_tim_onto_an_input_is_refused_and_the_input_kept(tmp_path, capsys, toa_inputs, which):
    ev, par, tpl = toa_inputs
    target = {"events": ev, "par": par, "template": tpl}[which]
    before = target.read_bytes()
    err = one_line_error(capsys, ["toa", "--events", str(ev), "--par", str(par), "--template",
                                  str(tpl), "--tim", str(target)])
    assert "--tim" in err and "same file as the input" in err
    assert target.read_bytes() == before


def test_tim_through_a_symlink_or_hard_link_to_an_input_is_refused(tmp_path, capsys, toa_inputs):
    ev, par, _ = toa_inputs
    (tmp_path / "sym.tim").symlink_to(ev)
    os.link(par, tmp_path / "hard.tim")
    for alias in ("sym.tim", "hard.tim"):
        err = one_line_error(capsys, ["toa", "--events", str(ev), "--par", str(par),
                                      "--tim", str(tmp_path / alias)])
        assert "same file as the input" in err
    assert ev.read_bytes() == NICER.read_bytes() and par.read_bytes() == J0218_PAR.read_bytes()


def _scenario(tmp_path, name="s", days="1.2") -> Path:
    text = (SCENARIOS / "static_1au_x.toml").read_text()
    text = text.replace('name = "static_1au_x"', f'name = "{name}"')
    text = text.replace("days = 60.0", f"days = {days}")
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_record_onto_the_scenario_is_refused(tmp_path, capsys):
    scn = _scenario(tmp_path)
    before = scn.read_bytes()
    err = one_line_error(capsys, ["run", str(scn), "--record", str(scn), "--quiet",
                                  "--out", str(tmp_path / "o")])
    assert "--record" in err and "same file as the input SCENARIO" in err
    assert scn.read_bytes() == before


def test_out_folder_holding_the_scenario_is_refused(tmp_path, capsys):
    scn = _scenario(tmp_path)
    err = one_line_error(capsys, ["run", str(scn), "--out", str(tmp_path), "--quiet"])
    assert "--out" in err and "contains the input SCENARIO" in err


@pytest.mark.parametrize("name", ["../../../../elsewhere/x", "/abs/x", "..", ".hidden", "a/b"])
def test_scenario_name_that_leaves_out_is_refused(tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    scn = _scenario(tmp_path, name=name)
    err = one_line_error(capsys, ["run", str(scn), "--quiet", "--no-plots"])
    assert "scenario.name" in err and "plain folder name" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]      # nothing written


def test_replay_of_a_recording_whose_name_leaves_out_is_refused(tmp_path, capsys, monkeypatch):
    # the recording's name is checked where the default folder is made, in the loop
    from sim.loop import closed_loop
    from sim.loop.record import Recording

    def fake_load(path, _model):
        return Recording(meta={"scenario": "../../x", "n_cycles": 0}, config={}, event_cycles=[],
                         events=None, uplinks=[])
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(closed_loop, "load_recording", fake_load)
    monkeypatch.setattr(closed_loop, "replay_records", lambda rec, progress: None)
    (tmp_path / "rec.fits").write_bytes(b"")
    err = one_line_error(capsys, ["replay", str(tmp_path / "rec.fits"), "--quiet"])
    assert "'../../x'" in err and "--out" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.fits"]


def test_scenario_file_larger_than_the_limit_is_refused_before_reading(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:              # sparse: 2 MiB of nothing on disk
        f.truncate(2 * 1024**2)
    err = one_line_error(capsys, ["run", str(big), "--quiet", "--out", str(tmp_path / "o")])
    assert "big.toml" in err and "above the limit 1048576 bytes" in err


def test_hil_checkpoint_that_is_a_fifo_or_too_large_is_not_read(tmp_path):
    # a restart that would block on a FIFO, or read a huge file whole, cold-starts instead
    from hil_stub.fsw_restart import MAX_CHECKPOINT_BYTES, load_checkpoint

    fifo = tmp_path / "ck.fifo"
    os.mkfifo(fifo)
    assert load_checkpoint(fifo) is None
    big = tmp_path / "ck.bin"
    with open(big, "wb") as f:
        f.truncate(MAX_CHECKPOINT_BYTES + 1)
    assert load_checkpoint(big) is None
    small = tmp_path / "ok.bin"
    small.write_bytes(b"XNCK")
    assert load_checkpoint(small) == b"XNCK"


@pytest.mark.parametrize("where", ["directory", "unwritable"])
def test_tim_into_a_directory_or_an_unwritable_place_is_refused_before_the_work(
        tmp_path, capsys, toa_inputs, monkeypatch, where):
    # refused in the flag checks, before any photon is read: the event reader must not run
    import sim.formats.ogip_events as ogip

    def not_reached(*a, **k):
        raise AssertionError("the work started before the output was checked")
    monkeypatch.setattr(ogip, "read_events", not_reached)
    ev, par, _ = toa_inputs
    target = str(tmp_path) if where == "directory" else "/proc/xnav_test.tim"
    err = one_line_error(capsys, ["toa", "--events", str(ev), "--par", str(par),
                                  "--tim", target])
    assert f"--tim {target}" in err


def test_trajectory_kind_of_the_wrong_type_is_refused(tmp_path, capsys):
    scn = _scenario(tmp_path)
    scn.write_text(scn.read_text().replace('kind = "static"', "kind = [1]"))
    err = one_line_error(capsys, ["run", str(scn), "--quiet", "--out", str(tmp_path / "o")])
    assert "trajectory.kind: must be a string" in err


def test_two_outputs_on_one_path_are_refused_before_the_run(tmp_path, capsys):
    # --out X --record X ended in IsADirectoryError after the whole run
    out = tmp_path / "o"
    rc = main(["run", "static_1au_x", "--days", "1", "--no-plots", "--quiet", "--out", str(out),
               "--record", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "two outputs cannot share a path" in err and not out.exists()


def test_a_recording_inside_the_output_folder_it_creates_is_accepted(tmp_path):
    out = tmp_path / "fresh"
    assert main(["run", "static_1au_x", "--days", "1", "--no-plots", "--quiet", "--out",
                 str(out), "--record", str(out / "rec.fits")]) == 0
    assert (out / "rec.fits").is_file()


def test_trajectory_plot_must_be_a_png(tmp_path, capsys):
    # matplotlib raised "Format 'toml' is not supported" after the design
    assert main(["trajectory", "--plot", str(tmp_path / "sc.toml")]) == 2
    assert "the plot is a PNG" in capsys.readouterr().err


def test_an_input_name_too_long_for_the_file_system_is_one_line(capsys):
    # `xnav run xxx...` (300 characters) raised OSError ENAMETOOLONG from Path.exists
    assert main(["run", "x" * 300]) == 2
    err = capsys.readouterr().err
    assert "SCENARIO: path of 300 characters (limit" in err and "Traceback" not in err
