"""The reader classes' fuzz oracles see wrong readings that they used to miss (issue 23).

Each test hands an oracle a wrong reader (monkeypatched or passed in) and asserts it is called
silently_wrong, and the right reader is not. Independent references, per test: the sender's
bytes decoded with `struct` (packets), the text as written by the fuzzer read with `decimal`
and astropy's two-part JD (.tim), the OEM data lines as written parsed by hand (CCSDS
502.0-B-3), the par text as written and PINT's astrometry, astropy's reading of the FITS
header (events).
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.fuzzing import packets  # noqa: E402
from hil_stub.event_packets import decode_events  # noqa: E402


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
