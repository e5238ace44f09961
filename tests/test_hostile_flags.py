"""Hostile inputs, flags and sizes of `xnav toa`: a flag that would be accepted silently or run
without bound is refused before the work, naming the flag, the value and the limit.

Truth: the flags' own meaning. --harmonics 0 gives a profile with no pulse (every TOA then
`low_snr` with sigma inf, exit 0 before); --min-weight is a photon-weight threshold and weights
are probabilities in [0, 1], so NaN kept no photon and was reported as 'no photons left'; --span
1e-3 on the real NICER file (0.28 d of data) asked for 2.4e7 spans (one TOA per photon, run time
without bound). A text file larger than any real .par (the NANOGrav DMX files are ~100 kB) is
refused before it is read whole.
"""

from __future__ import annotations


import pytest

from sim.cli import main
from cli_errors import J0218_PAR, NICER, one_line_error


@pytest.mark.parametrize("flag,value,expect", [
    ("--harmonics", "0", "--harmonics 0: out of range, must be 1 .. 64"),
    ("--harmonics", "100000", "--harmonics 100000: out of range, must be 1 .. 64"),
    ("--min-weight", "nan", "--min-weight nan: must be finite, >= 0 and <= 1"),
    ("--min-weight", "1.5", "--min-weight 1.5: must be finite, >= 0 and <= 1"),
    ("--span", "inf", "--span inf: must be finite"),
])
def test_flag_out_of_its_meaning_is_refused(capsys, flag, value, expect):
    err = one_line_error(capsys, ["toa", "--events", str(NICER), "--par", str(J0218_PAR),
                                  flag, value])
    assert expect in err


def test_span_that_would_give_a_toa_per_photon_is_refused_before_the_fit(capsys):
    err = one_line_error(capsys, ["toa", "--events", str(NICER), "--par", str(J0218_PAR),
                                  "--span", "1e-3"])
    assert "--span 0.001: 2.41e+07 spans" in err and "above the limit 10000" in err


def test_span_within_the_bound_still_gives_one_toa_per_span(capsys):
    # the file is barycentred (TIMEREF SOLARSYSTEM): its TIME column, read here with astropy,
    # is already the SSB time, so the photons per 2000 s span are counted from it directly
    import json

    import numpy as np
    from astropy.io import fits

    with fits.open(NICER) as h:
        t = np.sort(np.asarray(h["EVENTS"].data["TIME"], np.float64))
    per_span = np.bincount(np.floor((t - t[0]) / 2000.0).astype(int))
    assert main(["toa", "--events", str(NICER), "--par", str(J0218_PAR), "--span", "2000",
                 "--json"]) == 0
    toas = json.loads(capsys.readouterr().out)["toas"]
    assert [r["n_events"] for r in toas] == [int(n) for n in per_span if n > 0]


def test_oversized_par_and_template_are_refused_before_reading(tmp_path, capsys):
    big = tmp_path / "big.par"
    with open(big, "wb") as f:            # sparse: 17 MiB on disk costs nothing
        f.truncate(17 * 1024**2)
    err = one_line_error(capsys, ["toa", "--events", str(NICER), "--par", str(big)])
    assert "big.par" in err and "above the limit 16777216 bytes" in err
    err = one_line_error(capsys, ["toa", "--events", str(NICER), "--par", str(J0218_PAR),
                                  "--template", str(big)])
    assert "template" in err and "above the limit 16777216 bytes" in err


def test_template_directory_is_refused_as_such(tmp_path, capsys):
    err = one_line_error(capsys, ["toa", "--events", str(NICER), "--par", str(J0218_PAR),
                                  "--template", str(tmp_path)])
    assert "not a regular file" in err


# trials x --tobs: each flag within its own limit (1e6 trials, 1e8 s), the product days of work
# (the review: the Crab at --tobs 1e8 costs ~20 ms a trial in binned mode, measured, so 1e6
# trials are ~5.4 h; `budget` simulates every pulsar). Truth: the cost is per trial of simulated
# dwell, and the commands' own meaning says which trials simulate dwells.
@pytest.mark.parametrize("argv, flag", [
    (["toa", "--pulsar", "B0531+21", "--tobs", "1e8", "--trials", "1000000"], "--trials 1000000"),
    (["budget", "--pulsars", "B1937+21,B1821-24,J0437-4715", "--tobs", "1e8", "--toa-trials",
      "1000000", "--position-au", "1,0,0"], "--toa-trials 1000000"),
])
def test_trials_times_tobs_is_bounded_before_the_work(capsys, argv, flag):
    import time

    t0 = time.perf_counter()
    err = one_line_error(capsys, argv)
    assert time.perf_counter() - t0 < 10.0                  # refused before any trial
    assert f"{flag} x --tobs 1e+08 s = 1e+14 s of simulated dwells" in err
    assert "above the limit 1e+08 s" in err


def test_trials_times_tobs_bounds_only_what_simulates_dwells():
    from sim.cli import build_parser
    from sim.cli.checks import FlagError, check_args

    def check(argv):
        check_args(build_parser().parse_args(argv))

    check(["toa", "--pulsar", "B1937+21", "--tobs", "1e4", "--trials", "10000"])   # = the limit
    with pytest.raises(FlagError, match="--trials 10001 x --tobs"):
        check(["toa", "--pulsar", "B1937+21", "--tobs", "1e4", "--trials", "10001"])
    # budget's --trials draws Equation 2 (no dwells): its default 20000 at --tobs 5e4 is fine,
    # and --toa-trials is unused unless the instrument is simulated
    check(["budget", "--pulsars", "B1937+21", "--tobs", "5e4", "--position-au", "1,0,0"])
    check(["budget", "--pulsars", "B1937+21", "--tobs", "1e8", "--toa-trials", "1000000",
           "--instrument", "analytic", "--position-au", "1,0,0"])
