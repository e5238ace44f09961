"""Fuzz the inputs of xnav: scenarios, par files, recordings, event packets and CLI flags.

Seeded generators (numpy, seed 13) make bad or edge inputs; each is run and its outcome counted by
class: clear_error (the boundary's own exception, one line), ran_ok (accepted; for par files and
packets also checked physically plausible / identical to what was sent), traceback (any other
exception, or a Python traceback on stderr), hang (a subprocess past its timeout), silently_wrong
(accepted but detectably wrong: a non-finite or unphysical par value, a corrupted packet or
recording accepted with changed contents). Par files and packets are fuzzed in-process (>= 1e5
each by default); CLI flags in subprocesses with a timeout.

    python benchmarks/fuzz.py --json [--par N] [--packets N] [--scenarios N] [--cli N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ephemeris.offline import configure_astropy  # noqa: E402
from ephemeris.parfile import ParFile, ParFileError  # noqa: E402
from ephemeris.timing_model import TimingModel  # noqa: E402
from flightnav.interfaces import EVENT_DTYPE  # noqa: E402
from flightnav.load import model_from_text  # noqa: E402
from hil_stub import ccsds  # noqa: E402
from hil_stub.event_packets import PacketWriter, decode_events, instrument_link_filter  # noqa: E402
from sim.loop import closed_loop  # noqa: E402
from sim.loop.record import RecordingError, load_recording  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402

CLASSES = ("clear_error", "ran_ok", "traceback", "hang", "silently_wrong")
EXTREMES = ["nan", "inf", "-inf", "1e300", "-1e300", "1e-300", "0", "-1", "1e30", "''", "true",
            "[1, 2]", "99999999999999999999", "\"x\"", "1e400"]


def _mutate_lines(text: str, rng) -> str:
    lines = text.splitlines()
    op = rng.integers(4)
    if op == 0 and lines:                       # truncate
        return "\n".join(lines[:rng.integers(len(lines))])
    if op == 1 and lines:                       # delete a line
        del lines[rng.integers(len(lines))]
        return "\n".join(lines)
    i = int(rng.integers(len(lines))) if lines else 0
    if op == 2 and lines and "=" in lines[i] or (lines and " " in lines[i] and "=" not in text):
        sep = "=" if "=" in lines[i] else " "
        key = lines[i].split(sep, 1)[0]
        lines[i] = f"{key}{sep} {EXTREMES[rng.integers(len(EXTREMES))]}" if sep == "=" else \
            f"{key} {EXTREMES[rng.integers(len(EXTREMES))].strip(chr(39) + chr(34))}"
        return "\n".join(lines)
    raw = bytearray(text.encode())              # byte flip
    if raw:
        raw[rng.integers(len(raw))] ^= 1 << int(rng.integers(8))
    return raw.decode("utf-8", errors="replace")


def fuzz_scenarios(n, rng) -> Counter:
    base = scenario.packaged_path("cruise_to_mars").read_text(encoding="utf-8")
    static = scenario.packaged_path("static_1au_x").read_text(encoding="utf-8")
    out = Counter()
    refs = {0: scenario.loads(static).to_dict(), 1: scenario.loads(base).to_dict()}
    for k in range(n):
        text = _mutate_lines(base if k % 2 else static, rng)
        try:
            got = scenario.loads(text, source="fuzz.toml")
            out["ran_ok"] += 1
            # accepted with a changed value: legal when inside the stated limits (counted, so
            # the report shows how many mutations were values the schema allows)
            out["accepted_changed"] += got.to_dict() != refs[k % 2]
        except scenario.ScenarioError:
            out["clear_error"] += 1
        except Exception:
            out["traceback"] += 1
    return out


def _par_plausible(model) -> bool:
    vals = [model.f0_hz, model.f1, model.f2]
    return all(math.isfinite(v) for v in vals) and 0 < model.f0_hz < 2000 and abs(model.f1) < 1e-8


def fuzz_par(n, rng) -> Counter:
    bases = [p.read_text() for p in sorted((ROOT / "ephemeris/data/pulsars").glob("*.par"))]
    out = Counter()
    for k in range(n):
        text = _mutate_lines(bases[k % len(bases)], rng)
        try:
            model = TimingModel(ParFile.parse(text, source="fuzz.par"))
        except (ParFileError, ValueError, KeyError):
            out["clear_error"] += 1
            continue
        except Exception:
            out["traceback"] += 1
            continue
        out["ran_ok" if _par_plausible(model) else "silently_wrong"] += 1
    return out


def fuzz_packets(n, rng) -> Counter:
    """Each input: one event packet, mutated or not, through the driver's packet checks (header
    filter, CRC-16, then the event decoder) as `hil_stub.driver.PacketReceiver._parse` applies
    them. Accepted packets must decode to exactly the events sent."""
    hdr, pec = struct.Struct(">HHH"), struct.Struct(">H")
    filt, writer = instrument_link_filter(), PacketWriter()
    out, buf = Counter(), np.zeros(4096, dtype=EVENT_DTYPE)
    for k in range(n):
        ev = np.zeros(int(rng.integers(1, 64)), dtype=EVENT_DTYPE)
        ev["clock_ns"] = np.sort(rng.integers(0, 2**62, len(ev)))
        ev["energy_kev"] = rng.uniform(0.2, 12, len(ev))
        good = writer.event_packets(k, 0, ev)[0]
        pkt, op = bytearray(good), rng.integers(5)
        if op == 1:
            pkt[rng.integers(len(pkt))] ^= 1 << int(rng.integers(8))
        elif op == 2:
            pkt = pkt[:rng.integers(len(pkt))]
        elif op == 3:
            pkt = bytearray(rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8))
        elif op == 4:
            pkt += bytes(rng.integers(0, 256, int(rng.integers(1, 32)), dtype=np.uint8))
        try:
            if len(pkt) < 6 or not filt.check(*hdr.unpack_from(pkt, 0)):
                out["clear_error"] += 1
                continue
            plen = 6 + hdr.unpack_from(pkt, 0)[2] + 1
            if len(pkt) < plen or ccsds.crc16(bytes(pkt[:plen - 2])) != \
                    pec.unpack_from(pkt, plen - 2)[0]:
                out["clear_error"] += 1
                continue
            got = decode_events(bytes(pkt[:plen]), buf)
        except Exception:
            out["traceback"] += 1
            continue
        if got < 0:
            out["clear_error"] += 1
        elif got == len(ev) and np.array_equal(buf[:got], ev):
            out["ran_ok"] += 1
        else:
            out["silently_wrong"] += 1
    return out


def fuzz_recordings(n, rng, workdir: Path) -> Counter:
    src = workdir / "base.fits"
    scn = scenario.load_default().replace(scenario={"days": 2.0})
    closed_loop.run_scenario(scn, out_dir=workdir / "out", record_path=src, plots=False)
    ref = load_recording(src, model_from_text)
    raw, out = src.read_bytes(), Counter()
    for k in range(n):
        bad = bytearray(raw)
        for _ in range(int(rng.integers(1, 4))):
            bad[rng.integers(len(bad))] ^= 1 << int(rng.integers(8))
        p = workdir / "flip.fits"
        p.write_bytes(bytes(bad))
        try:
            rec = load_recording(p, model_from_text)
        except RecordingError:
            out["clear_error"] += 1
            continue
        except Exception:
            out["traceback"] += 1
            continue
        same = (np.array_equal(rec.events, ref.events) and rec.meta == ref.meta
                and np.array_equal(rec.event_cycles, ref.event_cycles)
                and rec.config == ref.config and repr(rec.uplinks) == repr(ref.uplinks))
        out["ran_ok" if same else "silently_wrong"] += 1
    return out


CLI_CASES = [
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
    "hil --fault-seed -1", "hil --faults stall_s=nan", "hil --faults garbage_max=1e12",
    "hil --faults stall_s=1e9", "hil --faults drop=2", "hil --pace inf",
    "run {fifo}", "replay {fifo}", "run {trunc}", "run {deep}", "hil --watchdog nan",
    "run --record nodir/x.fits", "run --out {fifo}/x",
]


def fuzz_cli(n, rng, workdir: Path, timeout_s: float) -> tuple[Counter, list]:
    fifo = workdir / "fifo.toml"
    if not fifo.exists():
        os.mkfifo(fifo)
    text = (ROOT / "sim/scenarios/cruise_to_mars.toml").read_text()
    trunc = workdir / "trunc.toml"
    trunc.write_text(text[: int(len(text) * 0.77)])
    deep = workdir / "deep.toml"
    deep.write_text("[scenario]\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    cases = [c.format(fifo=fifo, trunc=trunc, deep=deep) for c in CLI_CASES][:n]
    xnav = str(Path(sys.executable).parent / "xnav")
    out, bad = Counter(), []
    for case in cases:
        try:
            p = subprocess.run([xnav, *case.split()], capture_output=True, text=True,
                               timeout=timeout_s, stdin=subprocess.DEVNULL, cwd=workdir)
        except subprocess.TimeoutExpired:
            out["hang"] += 1
            bad.append((case[:80], "hang"))
            continue
        err = p.stderr.strip().splitlines()
        if "Traceback" in p.stderr:
            cls = "traceback"
        elif p.returncode != 0 and err and "error" in err[-1]:
            cls = "clear_error"
        elif p.returncode == 0:
            cls = "ran_ok"
        else:
            cls = "traceback"
        out[cls] += 1
        if cls not in ("clear_error",):
            bad.append((case[:80], cls, (err[-1] if err else "")[:160]))
    return out, bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--par", type=int, default=100_000)
    ap.add_argument("--packets", type=int, default=100_000)
    ap.add_argument("--scenarios", type=int, default=2000)
    ap.add_argument("--recordings", type=int, default=200)
    ap.add_argument("--cli", type=int, default=len(CLI_CASES))
    ap.add_argument("--cli-timeout-s", type=float, default=60.0)
    args = ap.parse_args()
    configure_astropy()
    rng = np.random.default_rng(args.seed)
    result, t0 = {}, time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, fn in (("packets", lambda: fuzz_packets(args.packets, rng)),
                         ("par", lambda: fuzz_par(args.par, rng)),
                         ("scenarios", lambda: fuzz_scenarios(args.scenarios, rng)),
                         ("recordings", lambda: fuzz_recordings(args.recordings, rng, work))):
            t = time.perf_counter()
            c = fn()
            result[name] = {k: c.get(k, 0) for k in CLASSES} | {
                "inputs": sum(c.get(k, 0) for k in CLASSES),
                "wall_s": round(time.perf_counter() - t, 1)}
            if "accepted_changed" in c:
                result[name]["accepted_changed"] = c["accepted_changed"]
        t = time.perf_counter()
        c, bad = fuzz_cli(args.cli, rng, work, args.cli_timeout_s)
        result["cli"] = {k: c.get(k, 0) for k in CLASSES} | {
            "inputs": sum(c.values()), "wall_s": round(time.perf_counter() - t, 1),
            "not_clear_errors": bad}
    result["total"] = {k: sum(r[k] for r in result.values()) for k in CLASSES}
    result["total"]["inputs"] = sum(result["total"].values())
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
