"""Hostile inputs whose refusal was unclear (the review): each is now one line that says what is
wrong in the terms of the input itself, and where.

- a FITS event file truncated inside its first table: astropy's "cannot reshape array of size
  480 into shape (3361,)", and a cut inside the table's header named the PRIMARY HDU; truth:
  the intact file's layout as astropy reads it (the table's rows, row length and data offset);
- `/dev/zero` (or a FIFO) as a scenario's `trajectory.oem_file`: "no such file: /dev/zero";
- a recording whose EVENTS hold CYCLE -1: "EVENTS: CYCLE 42 outside 0 .. 42" (the largest
  cycle, a valid one, instead of the bad one); truth: the row edited here with astropy;
- an unparsable dask scheduler address: "not reachable within 10 s (ValueError: missing port
  number ...)", after a connection attempt (10 s for port 99999); truth: dask's own address
  parser (distributed.comm.addressing) on the valid forms;
- `xnav par check` of a refused file: the verdict only on stdout with exit 1; now the same
  exit 1 (the check ran and refuses the file, the convention its --help states) with one line
  on stderr, and exit 2 when the check cannot run.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from astropy.io import fits

from sim.cli import main
from cli_errors import J0218_PAR, NICER, one_line_error


def _layout():
    with fits.open(NICER) as h:
        info = h["EVENTS"].fileinfo()
        return (int(info["hdrLoc"]), int(info["datLoc"]), int(h["EVENTS"].header["NAXIS2"]),
                int(h["EVENTS"].header["NAXIS1"]))


@pytest.mark.parametrize("where", ["data_at_a_block", "data_mid_block"])
def test_fits_cut_inside_its_first_table_names_rows_and_bytes(tmp_path, capsys, where):
    _, data_at, n_rows, row_bytes = _layout()
    size = data_at + 2880 if where == "data_at_a_block" else data_at + 22_560
    cut = tmp_path / "cut.evt"
    cut.write_bytes(NICER.read_bytes()[:size])
    err = one_line_error(capsys, ["toa", "--events", str(cut), "--par", str(J0218_PAR)])
    assert f"{cut} [EVENTS]: truncated inside this table" in err
    assert (f"declares {n_rows} rows of {row_bytes} bytes from byte {data_at}, the file ends at "
            f"byte {size} ({(size - data_at) // row_bytes} whole rows)") in err
    assert "reshape" not in err


def test_fits_cut_inside_the_tables_header_names_the_header(tmp_path, capsys):
    header_at, data_at, _, _ = _layout()
    size = header_at + 2880                       # block-aligned, inside the EVENTS header
    assert size < data_at
    cut = tmp_path / "cut.evt"
    cut.write_bytes(NICER.read_bytes()[:size])
    err = one_line_error(capsys, ["toa", "--events", str(cut), "--par", str(J0218_PAR)])
    assert f"{cut}: truncated or damaged after [PRIMARY]: the next extension's header is cut " \
           f"at byte {size}" in err


def _oem_scenario(tmp_path, oem_file) -> Path:
    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nextends = "defaults"\nname = "oem_probe"\ndays = 2.0\n'
                 f'[trajectory]\nkind = "oem"\noem_file = "{oem_file}"\n')
    return p


def test_a_device_or_fifo_as_oem_file_is_named_not_missing(tmp_path, capsys):
    fifo = tmp_path / "f.oem"
    os.mkfifo(fifo)
    for target in ("/dev/zero", str(fifo)):
        err = one_line_error(capsys, ["run", str(_oem_scenario(tmp_path, target)), "--out",
                                      str(tmp_path / "out"), "--no-plots", "--quiet"])
        assert f"trajectory.oem_file: {target} is not a regular file" in err
        assert "no such file" not in err
    err = one_line_error(capsys, ["run", str(_oem_scenario(tmp_path, tmp_path / "none.oem")),
                                  "--out", str(tmp_path / "out"), "--no-plots", "--quiet"])
    assert "trajectory.oem_file: no such file" in err           # a missing file still says so


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    from sim.loop import closed_loop
    from sim.scenario import schema as scenario

    d = tmp_path_factory.mktemp("rec")
    scn = scenario.load("short_consistency").replace(scenario={"days": 1.0})
    closed_loop.run_scenario(scn, out_dir=d / "out", record_path=d / "r.fits", plots=False)
    return d / "r.fits"


@pytest.mark.parametrize("row", [0, 5])
def test_a_recording_with_cycle_minus_one_names_the_row_and_the_value(short_recording, tmp_path,
                                                                      capsys, row):
    bad = tmp_path / "bad.fits"
    with fits.open(short_recording) as h:
        h = fits.HDUList([x.copy() for x in h])
        n_cycles = int(h[0].header["NCYCLE"])
        h["EVENTS"].data["CYCLE"][row] = -1
        h.writeto(bad, checksum=True)                 # checksums valid: the contents decide
    err = one_line_error(capsys, ["replay", str(bad), "--out", str(tmp_path / "out")])
    assert f"EVENTS row {row}: CYCLE -1 outside 0 .. {n_cycles - 1}" in err


@pytest.mark.parametrize("address, why", [
    ("garbage", "no port"),
    ("tcp://host:notaport", "port 'notaport' is not an integer in 1 .. 65535"),
    ("tcp://127.0.0.1:99999", "port '99999' is not an integer in 1 .. 65535"),
    ("::::", "an IPv6 host needs brackets"),
    ("tcp://[::1", "an IPv6 host is written [ADDR]:PORT"),
    ("http://x:1", "unknown scheme 'http'"),
])
def test_an_unparsable_scheduler_address_is_refused_before_connecting(capsys, address, why):
    t0 = time.perf_counter()
    err = one_line_error(capsys, ["ensemble", "short_consistency", "--seeds", "2", "--days",
                                  "0.5", "--engine", "dask", "--scheduler", address])
    assert time.perf_counter() - t0 < 5.0             # no 10 s connection attempt
    assert f"--scheduler {address!r}: not a dask scheduler address ({why}" in err
    assert "not reachable" not in err


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tls://node.example:8786",
                                     "127.0.0.1:8786", "tcp://[::1]:8786", "ws://h:1"])
def test_valid_scheduler_addresses_pass_and_agree_with_dask(address):
    pytest.importorskip("distributed")
    from distributed.comm.addressing import parse_address, parse_host_port

    from sim.cli.checks import check_scheduler_address

    check_scheduler_address(address)                  # does not raise
    scheme, loc = parse_address(address)             # dask reads the same address
    host, port = parse_host_port(loc)
    assert scheme in ("tcp", "tls", "ws") and 1 <= port <= 65535 and host


def test_par_check_refusal_is_said_on_stderr_with_the_documented_status(tmp_path, capsys):
    bad = tmp_path / "bad.par"
    bad.write_text("PSR X\nF0 abc\n")
    assert main(["par", "check", str(bad)]) == 1      # the check ran: the file is refused
    out, err = capsys.readouterr()
    assert "refused" in out
    assert err.strip() == f"xnav par check: refused: {bad}, line 2: field F0: bad number 'abc'"
    err = one_line_error(capsys, ["par", "check", str(tmp_path / "none.par")])
    assert "none.par" in err                           # could not run: exit 2
    from sim.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["par", "check", "--help"])
    assert "Exit status: 0 the file loads; 1 the check ran and refuses" in \
        " ".join(capsys.readouterr().out.split())
