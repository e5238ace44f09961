"""Checks of the `xnav` command-line flags common to several subcommands, before any work.

`sim.cli.main` calls `check_args(args)` for every subcommand: each flag a subcommand has is
checked here against a stated limit, and an error names the flag, the value and the limit (one
line, through the CLI's ValueError handler). Output paths are checked before the run, so a bad
`--record` or `--out` is not found only after hours of work.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from ephemeris.errors import InputError
from sim.cli.paths import check_outputs_apart, default_out_dir
from sim.scenario.limits import MAX_DAYS, MAX_DISTANCE_AU, MAX_SEED, MAX_SPEED_KMS

MAX_TRIALS = 1_000_000         # Monte Carlo trials (budget, paper, toa)
MAX_SEEDS = 1000               # ensemble members
MAX_PROCESSES = 64
MAX_TIMEOUT_S = 3600.0
MAX_PATH_CHARS = 4096
MAX_HARMONICS = 64             # profile from the data: 64 harmonics resolve 1/128 of a turn
# simulated dwells: trials x --tobs, the simulated observing time (3.2 years). Measured on this
# machine (xnav toa, 2026-12-22): ~4 ms a trial for B1937+21 at 1e3 s (events), ~0.1 s for the
# Crab at 1e4 s (8e4 photons), ~20 ms in binned mode (the Crab at 1e8 s), so the bound keeps a
# run to about 75 min at worst (1e6 trials of 100 s; 18 min for the Crab at 1e4 s), per pulsar
# of `xnav budget`; each bound alone (MAX_TRIALS, --tobs <= 1e8 s) allowed 1e14 s: days
MAX_TRIALS_X_TOBS_S = 1e8


class FlagError(InputError):
    """A command-line flag that cannot be used (out of range, missing, or in a combination that
    cannot run): names the flag, the value and the limit."""


def _int_in(flag, v, lo, hi):
    if v is not None and not lo <= v <= hi:
        raise FlagError(f"{flag} {v}: out of range, must be {lo} .. {hi}")


def _float_in(flag, v, lo, hi, lo_open=True):
    if v is None:
        return
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise FlagError(f"{flag} {v}: must be finite, {'>' if lo_open else '>='} {lo:g} and "
                        f"<= {hi:g}")


def _path_ok(flag, text) -> Path:
    if len(text) > MAX_PATH_CHARS or any(len(part) > 255 for part in Path(text).parts):
        raise FlagError(f"{flag}: path of {len(text)} characters (limit {MAX_PATH_CHARS}, "
                        f"255 per name)")
    p = Path(text)
    for anc in list(p.parents)[::-1]:
        if anc.exists() and not anc.is_dir():
            raise FlagError(f"{flag} {text}: {anc} is a file, not a directory")
    existing = next((a for a in [p.parent, *p.parent.parents] if a.exists()), Path("."))
    try:          # a real probe: permission bits say nothing for root or on /proc, /sys
        tempfile.TemporaryDirectory(dir=existing).cleanup()
    except OSError as exc:
        raise FlagError(f"{flag} {text}: cannot create files under {existing} "
                        f"({exc.strerror or exc})") from None
    return p


def check_out_dir(flag, text):
    p = _path_ok(flag, text)
    if p.exists() and not p.is_dir():
        raise FlagError(f"{flag} {text}: exists and is not a directory")


def check_out_file(flag, text, made_dir=None):
    """A file to write: its folder must exist, or be `made_dir` (the --out folder the command
    creates before writing into it)."""
    p = _path_ok(flag, text)
    parent_made = made_dir is not None and p.parent.resolve() == Path(made_dir).resolve()
    if not p.parent.is_dir() and not parent_made:
        raise FlagError(f"{flag} {text}: directory {p.parent} does not exist")
    if p.exists() and not p.is_file():
        raise FlagError(f"{flag} {text}: exists and is not a regular file (a directory, FIFO "
                        f"or device is refused)")


def _seed_count(text: str) -> int:
    text = text.strip()
    try:
        if "," in text:
            return len([s for s in text.split(",") if s.strip()])
        if "-" in text[1:]:
            lo, hi = text.split("-", 1)
            return int(hi) - int(lo) + 1
        return int(text)
    except ValueError:
        return 0          # parse_seeds gives its own error


def _vector_norm(flag, text, limit, unit):
    try:
        values = [float(x) for x in str(text).split(",")]
    except ValueError:
        return            # the subcommand's own parser names the bad text
    if len(values) == 3 and all(math.isfinite(x) for x in values):
        n = math.sqrt(sum(x * x for x in values))
        if not math.isfinite(n) or n > limit:
            raise FlagError(f"{flag} {text}: |v| = {n:g} {unit}, above the limit {limit:g} {unit}")


def check_args(args) -> None:
    """Check every flag the parsed `args` has (absent flags are skipped)."""
    get = lambda name: getattr(args, name, None)  # noqa: E731
    for name in ("seed", "fault_seed"):
        _int_in("--" + name.replace("_", "-"), get(name), 0, MAX_SEED)
    _float_in("--days", get("days"), 0.0, MAX_DAYS)
    for name in ("trials", "toa_trials"):
        _int_in("--" + name.replace("_", "-"), get(name), 1, MAX_TRIALS)
    _int_in("--processes", get("processes"), 1, MAX_PROCESSES)
    _float_in("--cycle-timeout", get("cycle_timeout"), 0.0, MAX_TIMEOUT_S)
    _float_in("--pace", get("pace"), 0.0, MAX_TIMEOUT_S, lo_open=False)
    _float_in("--tobs", get("tobs"), 0.0, 1e8)
    _int_in("--harmonics", get("harmonics"), 1, MAX_HARMONICS)
    _check_simulated_time(args)
    _float_in("--min-weight", get("min_weight"), 0.0, 1.0, lo_open=False)
    if get("min_weight") and hasattr(args, "weight_column") and not get("weight_column"):
        raise FlagError(f"--min-weight {get('min_weight'):g}: only with --weight-column NAME "
                        "(the weights it cuts on)")
    for name, flag in (("energy_kev", "--energy-kev"), ("pi_range", "--pi-range")):
        band = get(name)
        if isinstance(band, (list, tuple)) and len(band) == 2:
            lo, hi = band
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                raise FlagError(f"{flag} {lo:g} {hi:g}: the band is [LO, HI): LO and HI finite, "
                                "0 <= LO < HI")
    _float_in("--span", get("span"), 0.0, 1e10)
    if isinstance(get("seeds"), str) and _seed_count(get("seeds")) > MAX_SEEDS:
        raise FlagError(f"--seeds {get('seeds')}: {_seed_count(get('seeds'))} seeds, above the "
                        f"limit {MAX_SEEDS}")
    if isinstance(get("scheduler"), str):
        check_scheduler_address(get("scheduler"))
    if get("position_au") is not None:
        _vector_norm("--position-au", get("position_au"), MAX_DISTANCE_AU, "AU")
    if get("velocity_kms") is not None:
        _vector_norm("--velocity-kms", get("velocity_kms"), MAX_SPEED_KMS, "km/s")
    if isinstance(get("out"), str):
        # `par convert`, `phases`, `template`: there --out is the file written
        if get("par_command") == "convert" or get("out_is_file"):
            check_out_file("--out", get("out"))
        else:
            check_out_dir("--out", get("out"))
    if isinstance(get("record"), str):
        out = get("out") if get("par_command") != "convert" and not get("out_is_file") else None
        check_out_file("--record", get("record"), made_dir=out if isinstance(out, str) else None)
    if isinstance(get("plot"), str):
        check_out_file("--plot", get("plot"))
        if Path(get("plot")).suffix.lower() != ".png":
            raise FlagError(f"--plot {get('plot')}: the plot is a PNG; give a FILE.png")
    if isinstance(get("tim"), str):
        check_out_file("--tim", get("tim"))
    for name in ("truth_oem", "oem"):            # xnav run --truth-oem, xnav trajectory --oem
        if isinstance(get(name), str):
            out = get("out")
            check_out_file(OUTPUT_FLAGS[name], get(name),
                           made_dir=out if isinstance(out, str) else None)
    if isinstance(get("records"), str):        # numpy.save appends .npy when it is missing
        records = get("records")
        check_out_file("--records", records if records.endswith(".npy") else records + ".npy")
    check_outputs_apart(_outputs(args), input_paths(args))
    check_outputs_distinct(_outputs(args))


def _check_simulated_time(args) -> None:
    """trials x --tobs of the commands that simulate dwells: `xnav toa` (--trials, without
    --events) and `xnav budget --instrument simulated` (--toa-trials; its --trials draws
    Equation 2, whose cost does not grow with --tobs)."""
    tobs = getattr(args, "tobs", None)
    if tobs is None or not math.isfinite(tobs) or tobs <= 0:
        return                                      # --tobs's own check names it
    if getattr(args, "toa_trials", None) is not None:
        if getattr(args, "instrument", "simulated") != "simulated":
            return
        flag, trials = "--toa-trials", args.toa_trials
    elif getattr(args, "trials", None) is not None and not getattr(args, "events", None):
        flag, trials = "--trials", args.trials
    else:
        return
    if trials * tobs > MAX_TRIALS_X_TOBS_S:
        raise FlagError(f"{flag} {trials} x --tobs {tobs:g} s = {trials * tobs:.3g} s of "
                        f"simulated dwells, above the limit {MAX_TRIALS_X_TOBS_S:g} s (over an hour "
                        f"of work): fewer trials or a shorter --tobs")


# the address schemes dask.distributed connects a client over (distributed.comm: tcp the default
# when none is given; inproc is in-process only, no use from a command line)
DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def check_scheduler_address(text: str) -> None:
    """--scheduler: [SCHEME://]HOST:PORT, HOST a name, an IPv4 address or [IPv6], PORT 1..65535.
    A text that is no address was reported as "not reachable within 10 s" after a connection
    attempt; it is refused here, before any, saying what is wrong with it."""
    def bad(why):
        raise FlagError(f"--scheduler {text!r}: not a dask scheduler address ({why}; the form "
                        f"is SCHEME://HOST:PORT, scheme {'/'.join(DASK_SCHEMES)}, e.g. "
                        "tcp://10.0.0.5:8786)")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme not in DASK_SCHEMES:
        bad(f"unknown scheme {scheme!r}")
    if rest.startswith("["):
        host, close, tail = rest[1:].partition("]")
        if not close or not host or not tail.startswith(":"):
            bad("an IPv6 host is written [ADDR]:PORT")
        port = tail[1:]
    else:
        host, colon, port = rest.rpartition(":")
        if not colon:
            bad("no port")
        if ":" in host:
            bad("an IPv6 host needs brackets, [ADDR]:PORT")
    if not host or any(c.isspace() or c in "/?#@[]" for c in host):
        bad(f"host {host!r}")
    if not (port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        bad(f"port {port!r} is not an integer in 1 .. 65535")


def check_outputs_distinct(outputs: dict[str, str]) -> None:
    """Two outputs may not be one path (`--out X --record X` failed after the whole run); a
    file may sit inside the output folder."""
    seen = {}
    for flag, text in outputs.items():
        key = Path(text).resolve()
        if key in seen:
            raise FlagError(f"{flag} {text} is the same path as {seen[key][0]} {seen[key][1]}: "
                            "two outputs cannot share a path")
        seen[key] = (flag, text)


# flags whose value is a file the command reads (a scenario only when it names a file: else it is
# a packaged name), and flags whose value is a file or folder it writes
INPUT_FLAGS = {"scenario": "SCENARIO", "events": "--events", "par": "--par", "orbit": "--orbit",
               "template": "--template", "file": "FILE", "recording": "RECORDING"}
OUTPUT_FLAGS = {"out": "--out", "record": "--record", "plot": "--plot", "tim": "--tim",
                "records": "--records", "truth_oem": "--truth-oem", "oem": "--oem"}


def input_paths(args) -> dict[str, str]:
    found = {}
    for name, flag in INPUT_FLAGS.items():
        v = getattr(args, name, None)
        if not isinstance(v, str):
            continue
        # a name too long for the file system is no file: os.stat raises, Path.exists does not
        # swallow ENAMETOOLONG
        if len(v) > MAX_PATH_CHARS or any(len(part) > 255 for part in Path(v).parts):
            raise FlagError(f"{flag}: path of {len(v)} characters (limit {MAX_PATH_CHARS}, "
                            "255 per name)")
        if name != "scenario" or Path(v).exists():
            found[flag] = v
    return found


def _outputs(args) -> dict[str, str]:
    found = {flag: getattr(args, name) for name, flag in OUTPUT_FLAGS.items()
             if isinstance(getattr(args, name, None), str)}
    if "--records" in found and not found["--records"].endswith(".npy"):
        found["--records"] += ".npy"
    return found


def out_dir_for(args, name: str, suffix: str = "") -> Path:
    """The output folder of a run: --out, or out/<name><suffix> checked as --out is (inside
    out/, writable, apart from the inputs) before the work."""
    if isinstance(getattr(args, "out", None), str):
        return Path(args.out)
    out = default_out_dir(name, suffix)
    check_out_dir("--out (default)", str(out))
    check_outputs_apart({"--out (default)": str(out)}, input_paths(args))
    return out
