"""The `xnav` command, in subprocesses with a timeout and a 3 GB address-space limit: the fixed
hostile cases, and seeded flag and file fuzz of `toa` on the real event files, `par check`,
`par convert`, `run --record` and `ensemble --engine dask` against schedulers that answer
garbage (`junk_server`).

Oracle per case:
- hang: past the timeout; traceback: 'Traceback' on stderr, or an exit status other than 0/2;
- clear_error: exit status 2 and the last stderr line an 'error:' line (or `par check`'s
  documented exit 1 with its JSON verdict 'refused' and the line 'refused: ...' on stderr);
- an accepted run (exit 0) is ran_ok only if the files it was given are unchanged (SHA-256
  before and after: a command never overwrites its inputs), its `--json` output parses, and,
  for `par convert`, the converted file's phase (our `TimingModel`) equals PINT's absolute
  phase of the file it was given at three epochs (tolerance as for par files); else
  silently_wrong.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from benchmarks.fuzzing import par as par_fuzz
from benchmarks.fuzzing.fitsmut import mutate_table_file
from benchmarks.fuzzing.junk_server import JunkServers
from benchmarks.fuzzing.outcomes import Tally
from benchmarks.fuzzing.textmut import mutate_lines

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT / "tests/data/real"
NICER_EVT = REAL / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
NICER_PAR = REAL / "PSR_J0218+4232.par"
FERMI_EVT = REAL / "J0030+0451_w323_ft1weights.fits"
FERMI_PAR = REAL / "J0030+0451_post.par"
FT2 = REAL / "lat_spacecraft_weekly_w323_p202_v001.fits"
TEMPLATE = REAL / "templateJ0030.3gauss"
TZR_PAR = ROOT / "tests/data/par_probes/tzr_observatory.par"
MEMORY_LIMIT_B = 3 << 30

FIXED = [
    "run --seed -1", "run --seed 99999999999", "run --days 4000", "run --days nan",
    "run --days -1", "run --out /etc/passwd/x", "run --record /tmp", "run " + "x" * 5000,
    "run --record /proc/x/y.fits", "replay /dev/null", "replay /etc/passwd", "replay /tmp",
    "budget --pulsars B1937+21 --tobs 1e4 --position-au 1e300,0,0",
    "budget --pulsars B1937+21 --tobs 1e4 --position-au 1,0,0 --trials 1000000000000",
    "budget --pulsars B1937+21 --tobs nan --position-au 1,0,0",
    "budget --pulsars NOPE --tobs 1e4 --position-au 1,0,0",
    "budget --pulsars B1937+21 --tobs 1e4 --position-au 1,0",
    "budget --pulsars B1937+21 --tobs 1e4 --position-au 1,0,0 --velocity-kms 1e6,0,0",
    "ensemble --seeds 1-1000000000", "ensemble --seeds 1000000", "ensemble --processes 0",
    "paper --trials 1", "paper --trials 1000000000000", "toa --pulsar B1937+21 --tobs -5",
    "toa --pulsar B1937+21 --tobs 1e4 --trials 0", "hil --cycle-timeout nan",
    # trials x --tobs: each within its own limit, days of work together
    "toa --pulsar B0531+21 --tobs 1e8 --trials 1000000",
    "budget --pulsars B1937+21 --tobs 1e8 --toa-trials 1000000 --position-au 1,0,0",
    "hil --fault-seed -1", "hil --faults stall_s=nan", "hil --faults garbage_max=1e12",
    "hil --faults stall_s=1e9", "hil --faults drop=2", "hil --pace inf",
    "run {fifo}", "replay {fifo}", "run {trunc}", "run {deep}", "hil --watchdog nan",
    "run --record nodir/x.fits", "run --out {fifo}/x",
    # the par and output paths of the real-data and par commands
    "par check {dir}", "par check /dev/zero", "par check {fifo}", "par check /nonexistent.par",
    "toa --events {nicer_evt} --par {dir}", "toa --events {nicer_evt} --par /dev/zero",
    "toa --events {nicer_evt} --par {fifo}", "toa --events {dir} --par {nicer_par}",
    "toa --events /dev/zero --par {nicer_par}", "toa --events {nicer_evt} --par {nicer_par} --tim {dir}",
    "toa --events {nicer_evt} --par {nicer_par} --tim {nicer_evt}",
    "toa --events {nicer_evt} --par {nicer_par} --tim {nicer_par}",
    "par convert {tzr_par} --out {tzr_par}", "par convert {tzr_par} --out {dir}",
    "run short_consistency --days 0.01 --record {scenario} --no-plots --quiet",
    "run {scenario} --days 0.01 --record {scenario} --no-plots --quiet",
]

TOA_FLAGS = {
    "--span": ["1e-3", "0", "-1", "nan", "inf", "1e9", "600", "1e-300"],
    "--harmonics": ["0", "-1", "1", "1000", "1000000000"],
    "--min-weight": ["nan", "-1", "2", "0.5", "inf", "1e-300"],
    "--energy-kev": ["nan 1", "5 1", "0.3 12", "-1 1e9", "inf inf"],
    "--pi-range": ["0 0", "-5 10", "1200 30", "30 1200"],
    "--weight-column": ["NOPE", "TIME", "PSRJ0030+0451", "ENERGY"],
}


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_B, MEMORY_LIMIT_B))


def _sha(paths) -> dict:
    out = {}
    for p in paths:
        p = Path(p)
        out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
    return out


def _setup(workdir: Path) -> dict:
    fifo = workdir / "fifo.toml"
    if not fifo.exists():
        os.mkfifo(fifo)
    text = (ROOT / "sim/scenarios/cruise_to_mars.toml").read_text()
    (workdir / "trunc.toml").write_text(text[: int(len(text) * 0.77)])
    (workdir / "deep.toml").write_text("[scenario]\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    (workdir / "adir").mkdir(exist_ok=True)
    scn = workdir / "s.toml"
    scn.write_text((ROOT / "sim/scenarios/short_consistency.toml").read_text())
    copies = {}
    for name, src in (("nicer_evt", NICER_EVT), ("nicer_par", NICER_PAR), ("tzr_par", TZR_PAR)):
        dst = workdir / src.name
        dst.write_bytes(src.read_bytes())
        copies[name] = dst
    return dict(fifo=fifo, trunc=workdir / "trunc.toml", deep=workdir / "deep.toml",
                dir=workdir / "adir", scenario=scn, **copies)


def _restore_copies(paths: dict) -> None:
    for name, src in (("nicer_evt", NICER_EVT), ("nicer_par", NICER_PAR), ("tzr_par", TZR_PAR),
                      ("scenario", ROOT / "sim/scenarios/short_consistency.toml")):
        dst = Path(paths[name])
        if dst.is_dir():
            continue
        data = src.read_bytes()
        if not dst.is_file() or dst.read_bytes() != data:
            dst.write_bytes(data)


def _toa_case(rng, workdir: Path, k: int):
    """A `toa --events` command line on real data with one fuzzed flag or file."""
    fermi = k % 2 == 1
    args = {"--events": str(FERMI_EVT if fermi else NICER_EVT),
            "--par": str(FERMI_PAR if fermi else NICER_PAR)}
    if fermi:
        args.update({"--orbit": str(FT2), "--weight-column": "PSRJ0030+0451",
                     "--template": str(TEMPLATE)})
    op = int(rng.integers(4))
    if op == 0:
        flag = list(TOA_FLAGS)[int(rng.integers(len(TOA_FLAGS)))]
        args[flag] = TOA_FLAGS[flag][int(rng.integers(len(TOA_FLAGS[flag])))]
    elif op == 1:                                   # a mutated par file
        p = workdir / f"m{k}.par"
        p.write_text(mutate_lines(Path(args["--par"]).read_text(), rng))
        args["--par"] = str(p)
    else:                                           # a mutated event or orbit file
        key = "--orbit" if fermi and op == 3 else "--events"
        raw, _ = mutate_table_file(Path(args[key]).read_bytes(), rng,
                                   ("EVENTS", "SC_DATA"), ("TIME", "START", "SC_POSITION"))
        p = workdir / f"m{k}.fits"
        p.write_bytes(raw)
        args[key] = str(p)
    args["--tim"] = str(workdir / f"out{k}.tim")
    argv = ["toa"] + [x for kv in args.items() for x in (kv[0], *kv[1].split())] + ["--json"]
    inputs = [v for f, v in args.items() if f in ("--events", "--par", "--orbit", "--template")]
    return argv, inputs


def _par_case(rng, workdir: Path, k: int, convert: bool):
    base = TZR_PAR.read_text() if convert else par_fuzz.base_texts()[k % 10]
    p = workdir / f"p{k}.par"
    p.write_text(mutate_lines(base, rng) if rng.random() < 0.8 else base)
    if convert:
        return ["par", "convert", str(p), "--out", str(workdir / f"c{k}.par")], [str(p)]
    return ["par", "check", str(p), "--json"], [str(p)]


def _convert_wrong(argv) -> str:
    """'' when the converted file's phase equals PINT's of the file given (see module)."""
    from ephemeris.parfile import ParFile
    from ephemeris.timing_model import TimingModel

    src, out = Path(argv[2]).read_text(), Path(argv[4])
    k, f = TimingModel(ParFile.read(out)).phase(par_fuzz.epochs())
    verdict, why = par_fuzz.pint_compare(src, np.asarray(k), np.asarray(f, np.float64))
    return why if verdict == "disagree" else ""


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_case(argv, inputs, workdir: Path, timeout_s: float):
    """(class, why) of one command line."""
    xnav = str(Path(sys.executable).parent / "xnav")
    before = _sha(inputs)
    # its own process group: on a timeout the whole group goes (pool or dask workers too)
    proc = subprocess.Popen([xnav, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL, cwd=workdir,
                            preexec_fn=_limit_memory, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _kill_group(proc.pid)
        proc.communicate()
        return "hang", f"no answer in {timeout_s:g} s"
    _kill_group(proc.pid)                     # anything it left behind
    p = subprocess.CompletedProcess(argv, proc.returncode, stdout, stderr)
    err = p.stderr.strip().splitlines()
    last = err[-1] if err else ""
    if argv[:2] == ["par", "check"] and p.returncode == 1 and "Traceback" not in p.stderr:
        try:                                   # exit 1: the documented verdict 'refused',
            if (json.loads(p.stdout).get("status") == "refused"      # said on stderr too
                    and last.startswith("xnav par check: refused: ")):
                return "clear_error", ""
        except ValueError:
            pass
    if "Traceback" in p.stderr or p.returncode not in (0, 2):
        return "traceback", f"exit {p.returncode}: {last[:200]}"
    if p.returncode == 2:
        return ("clear_error", "") if "error" in last else ("traceback", f"exit 2: {last[:200]}")
    if _sha(inputs) != before:
        return "silently_wrong", "exit 0 and an input file was overwritten"
    if "--json" in argv:
        try:
            json.loads(p.stdout)
        except ValueError:
            return "silently_wrong", "exit 0 and --json output that is not JSON"
    if argv[:2] == ["par", "convert"]:
        try:
            why = _convert_wrong(argv)
        except Exception as exc:  # noqa: BLE001 -- a converted file we cannot read back
            why = f"converted file unreadable: {type(exc).__name__}: {exc}"
        if why:
            return "silently_wrong", why
    return "ran_ok", ""


def fuzz_cli(n: int, rng, workdir: Path, timeout_s: float = 60.0) -> Tally:
    """The fixed cases, three dask junk-scheduler cases, then generated ones up to n in all
    (toa 40 %, par check 40 %, par convert 20 %)."""
    paths = _setup(workdir)
    cases = [(shlex.split(c.format(**paths), posix=True) if "{" in c else c.split(),
              [str(paths[k]) for k in ("nicer_evt", "nicer_par", "tzr_par", "scenario")])
             for c in FIXED]
    tally = Tally()
    with JunkServers() as junk:
        for address in junk.addresses:
            cases.append((["ensemble", "short_consistency", "--seeds", "1", "--days", "0.5",
                           "--engine", "dask", "--scheduler", address, "--quiet"], []))
        k = 0
        while len(cases) < n:
            r = rng.random()
            if r < 0.4:
                cases.append(_toa_case(rng, workdir, k))
            else:
                cases.append(_par_case(rng, workdir, k, convert=r > 0.8))
            k += 1
        for argv, inputs in cases[:n]:
            _restore_copies(paths)          # a case that overwrote its inputs spoils no other
            cls, why = run_case(argv, inputs, workdir, timeout_s)
            tally.add(cls, " ".join(a if len(a) < 80 else a[:20] + "..." for a in argv)
                      .replace(str(workdir), "WORK").replace(str(ROOT), "ROOT"), why)
    return tally
