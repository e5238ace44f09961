"""Recordings (`sim.loop.record.load_recording`, what `xnav replay` reads), in process: a real
2-day recording with 1-3 bits flipped anywhere in the file.

Oracle: the unflipped file is the truth; an accepted flipped file must load identical to it
(events, metadata, event cycles, configuration, uplinks), else silently_wrong (a flip in FITS
padding legitimately changes nothing). A refusal is a RecordingError (InputError), one line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.fuzzing.outcomes import Tally
from ephemeris.errors import InputError
from flightnav.load import model_from_text
from sim.loop import closed_loop
from sim.loop.record import load_recording
from sim.scenario import schema as scenario


def same(a, b) -> bool:
    return (np.array_equal(a.events, b.events) and a.meta == b.meta
            and np.array_equal(a.event_cycles, b.event_cycles)
            and a.config == b.config and repr(a.uplinks) == repr(b.uplinks))


def fuzz_recordings(n: int, rng, workdir: Path, loader=load_recording) -> Tally:
    src = workdir / "base.fits"
    scn = scenario.load_default().replace(scenario={"days": 2.0})
    closed_loop.run_scenario(scn, out_dir=workdir / "out", record_path=src, plots=False)
    ref = load_recording(src, model_from_text)
    raw, tally = src.read_bytes(), Tally()
    path = workdir / "flip.fits"
    for _ in range(n):
        bad = bytearray(raw)
        flips = []
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(len(bad)))
            bad[i] ^= 1 << int(rng.integers(8))
            flips.append(i)
        path.write_bytes(bytes(bad))
        what = f"bits flipped at bytes {flips} of {len(raw)}"
        try:
            rec = loader(path, model_from_text)
        except InputError as exc:
            tally.error(exc, (InputError,), what)
            continue
        except Exception as exc:  # noqa: BLE001
            tally.add("traceback", what, f"{type(exc).__name__}: {exc}")
            continue
        if same(rec, ref):
            tally.add("ran_ok")
        else:
            tally.add("silently_wrong", what, "accepted with contents that differ")
    return tally
