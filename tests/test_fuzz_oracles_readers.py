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

from benchmarks.fuzzing import events, oem, packets, par, tim  # noqa: E402
from ephemeris import par_astrometry  # noqa: E402
from sim.formats import ogip_events  # noqa: E402
from sim.formats.oem import read_oem  # noqa: E402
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


def test_oem_values_off_by_3_mps_or_1_km_seen_and_right_reader_clean(tmp_path):
    base = oem.base_text(tmp_path)
    written = oem.written_states(base)
    path = tmp_path / "w.oem"
    path.write_text(base)

    def doctored(c, dx):
        def reader(p):
            times, xv, cov = read_oem(p)
            xv = xv.copy()
            xv[:, c] = xv[:, c] * dx[0] + dx[1]
            return times, xv, cov
        return reader

    assert oem.judge(path, written=written) == ("ran_ok", "")
    for c, dx in ((3, (1.0001, 0.0)), (4, (1.0001, 0.0)), (0, (1.0, 1e3)), (2, (1.0, 1e3))):
        cls, why = oem.judge(path, reader=doctored(c, dx), written=written)
        assert cls == "silently_wrong" and "written" in why, (c, why)
    # a line the mutation changed is not judged by its written values; the others still are
    lines = base.splitlines()
    k = lines.index(oem.data_lines(base)[5])
    lines[k] = lines[k].replace(lines[k].split()[4], "1.0e+01")
    path.write_text("\n".join(lines) + "\n")
    assert oem.values_wrong(*read_oem(path, check_dynamics=False)[:2], path.read_text(),
                            written) == ""


def test_events_fixed_inputs_see_timezero_ignored_and_right_reader_clean(tmp_path, monkeypatch):
    bases = events.base_files()
    path = tmp_path / "e.fits"

    def verdicts():
        out = []
        for what, b, edits in events.FIXED[:2]:         # TIMEZERO in EVENTS, in every table
            raw = events.fixed_mutation(bases[b], edits)
            path.write_bytes(raw)
            out.append(events.judge(path, raw)[0])
        return out

    assert verdicts() == ["ran_ok", "ran_ok"]
    real = ogip_events._decimal_keyword
    monkeypatch.setattr(ogip_events, "_decimal_keyword", lambda path, hdu, primary, key, *a, **k:
                        None if key == "TIMEZERO" else real(path, hdu, primary, key, *a, **k))
    assert verdicts() == ["silently_wrong", "silently_wrong"]


def test_events_split_timezero_is_in_the_oracle(tmp_path):
    """TIMEZERI + TIMEZERF with no TIMEZERO (PINT's fits_utils reads the pair): the oracle's
    times are those of the same file with TIMEZERO = TIMEZERI + TIMEZERF."""
    base = events.base_files()[0]
    split = events.hdul_from_bytes(events.fixed_mutation(base, events.FIXED[2][2]))
    single = events.hdul_from_bytes(events.fixed_mutation(base, {"EVENTS": {"TIMEZERO": 100.5},
                                                                 "GTI": {"TIMEZERO": 100.5}}))
    t_split, t_single = events.expected_rows(split)[0], events.expected_rows(single)[0]
    t_plain = events.expected_rows(events.hdul_from_bytes(base))[0]
    assert np.allclose(t_split, t_single, rtol=0, atol=1e-6)
    assert np.allclose(t_split - t_plain, 100.5, rtol=0, atol=1e-6)


def test_par_astrometry_sees_pmra_dropped_and_right_reader_clean(monkeypatch):
    """Reference: PINT's AstrometryEquatorial.ssb_to_psb_xyz_ICRS of the same text."""
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    text = next(t for t in par.base_texts() if "PMRA" in t and "RAJ" in t)
    want = par.pint_direction(text)
    assert par.astro_wrong(text, want) == ""
    real = par_astrometry.equatorial_astrometry
    monkeypatch.setattr(par_astrometry, "equatorial_astrometry",
                        lambda pf: real(pf)._replace(pmra_cosdec_mas_yr=0.0))
    assert "direction off PINT's" in par.astro_wrong(text, want)
    # the loop judges a mutated text by its base's PINT direction only if its astrometric
    # lines are the base's, as written
    other = text.replace("\nF0 ", "\n# a comment\nF0 ")
    moved = "\n".join(ln if not ln.startswith("PMRA") else "PMRA 0" for ln in text.splitlines())
    assert par.astro_lines(other) == par.astro_lines(text) != par.astro_lines(moved)
