"""The reader classes' fuzz oracles see wrong readings that they used to miss (issue 23).

Each test hands an oracle a wrong reader (monkeypatched or passed in) and asserts it is called
silently_wrong, and the right reader is not. Independent references, per test: the sender's
bytes decoded with `struct` (packets), the text as written by the fuzzer read with `decimal`
and astropy's two-part JD (.tim), the OEM data lines as written parsed by hand (CCSDS
502.0-B-3), the par text as written and PINT's astrometry, astropy's reading of the FITS
header (events).
"""

import dataclasses
import sys
from decimal import Decimal
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.fuzzing import packets, tim  # noqa: E402
from hil_stub.event_packets import decode_events  # noqa: E402
from sim.formats.tim import read_tim  # noqa: E402


def flags_swapped(packet, out):
    n = decode_events(packet, out)
    if n > 1:
        out[0]["flags"], out[1]["flags"] = int(out[1]["flags"]), int(out[0]["flags"])
    return n


def test_packets_swapped_flags_seen_and_right_decoder_clean():
    bad = packets.fuzz_packets(200, np.random.default_rng(1), decoder=flags_swapped)
    assert bad.counts["silently_wrong"] > 20
    good = packets.fuzz_packets(200, np.random.default_rng(1))
    assert good.counts["silently_wrong"] == 0 and good.counts["ran_ok"] > 20


def tim_one_ns_late(path):
    return [dataclasses.replace(t, mjd=t.mjd + Decimal(1e-9) / 86400) for t in read_tim(path)]


def tim_last_flag_dropped(path):
    return [dataclasses.replace(t, flags=dict(list(t.flags.items())[:-1])) for t in read_tim(path)]


def test_tim_one_ns_and_a_dropped_flag_seen_and_right_reader_clean(tmp_path):
    for wrong, tag in ((tim_one_ns_late, "ns off"), (tim_last_flag_dropped, "flags read")):
        bad = tim.fuzz_tim(16, np.random.default_rng(5), tmp_path, pint_fraction=0, reader=wrong)
        assert bad.counts["silently_wrong"] >= 8, (tag, bad.counts)
        assert all(tag in e["why"] for e in bad.examples["silently_wrong"])
    good = tim.fuzz_tim(16, np.random.default_rng(5), tmp_path, pint_fraction=0)
    assert good.counts["silently_wrong"] == 0 and good.counts["ran_ok"] >= 8, good.counts
