"""Command-line flags are checked before any work: one line naming the flag, value and limit.

No numerical reference is involved; each case is an input the issue's hostile-user pass found
accepted, crashing or unclear, and the expected text is the limit stated in sim/cli/checks.py.
"""

from __future__ import annotations

import os

import pytest

from sim.cli import main


@pytest.mark.parametrize("argv, pattern", [
    (["run", "--seed", "-1"], r"--seed -1: out of range, must be 0 \.\. 4294967295"),
    (["run", "--days", "4000"], r"--days 4000.0: must be finite, > 0 and <= 2191"),
    (["run", "--days", "nan"], r"--days nan"),
    (["run", "--out", "/etc/passwd/x"], r"--out /etc/passwd/x: /etc/passwd is a file"),
    (["run", "--record", "/tmp"], r"--record /tmp: exists and is not a regular file"),
    (["run", "--record", "no_such_dir_p13/x.fits"], r"directory no_such_dir_p13 does not exist"),
    (["run", "--out", "x" * 5000], r"--out: path of 5000 characters"),
    (["budget", "--pulsars", "B1937+21", "--tobs", "1e4", "--position-au", "1e300,0,0"],
     r"--position-au 1e300,0,0: .* above the limit 1000 AU"),
    (["budget", "--pulsars", "B1937+21", "--tobs", "1e4", "--position-au", "1,0,0",
      "--trials", "1000000000000"], r"--trials 1000000000000: out of range"),
    (["ensemble", "--seeds", "1-1000000000"], r"--seeds 1-1000000000: 1000000000 seeds"),
    (["hil", "--cycle-timeout", "nan"], r"--cycle-timeout nan"),
    (["hil", "--fault-seed", "-1"], r"--fault-seed -1"),
    (["hil", "--faults", "stall_s=nan"], r"stall_s = nan out of range"),
    (["hil", "--faults", "garbage_max=1000000000000"], r"garbage_max = 1000000000000 out of"),
    # output files written at the end of the work, checked before it (no OSError traceback)
    (["hil", "--records", "no_such_dir_p13/r.npy"], r"--records .*no_such_dir_p13 does not exist"),
    (["toa", "--events", "e.fits", "--par", "p.par", "--tim", "no_such_dir_p13/x.tim"],
     r"--tim .*no_such_dir_p13 does not exist"),
    (["par", "convert", "p.par", "--out", "no_such_dir_p13/c.par"],
     r"--out .*no_such_dir_p13 does not exist"),
])
def test_bad_flag_is_one_line_naming_it(argv, pattern, capsys):
    import re

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert re.search(pattern, err), err


def test_fifo_as_scenario_and_recording_is_refused(tmp_path, capsys):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    assert main(["run", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    assert main(["replay", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_par_convert_out_is_a_file_that_may_exist(tmp_path, capsys):
    """`par convert --out` names the file written (not a directory, as --out elsewhere)."""
    src = tmp_path / "tzr.par"
    src.write_text("PSR J0000+0000\nF0 100\nPEPOCH 55000\nRAJ 01:00:00\nDECJ 10:00:00\n"
                   "TZRMJD 55000\nTZRSITE @\nTZRFRQ 0\n")
    out = tmp_path / "converted.par"
    out.write_text("old\n")
    assert main(["par", "convert", str(src), "--out", str(out)]) == 0
    assert "converted by PINT" in out.read_text()          # the old content replaced
