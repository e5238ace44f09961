"""Recordings carry FITS DATASUM/CHECKSUM per table and a validated load document.

Independent reference: the checksums are the FITS standard's (Seaman et al., FITS Checksum
Proposal), written and verified by astropy.io.fits; the corruptions below are made with plain
byte flips and astropy, not with our writer.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from astropy.io import fits

from flightnav.load import model_from_text
from sim.loop import closed_loop
from sim.scenario import schema as scenario
from sim.loop.record import RecordingError, load_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    scn = scenario.load_default().replace(scenario={"days": 2.0})
    closed_loop.run_scenario(scn, out_dir=d / "out", record_path=d / "r.fits", plots=False)
    return d / "r.fits"


def _events_data_span(path):
    with fits.open(path) as h:
        hdu = h["EVENTS"]
        start = hdu._data_offset
        return start, start + hdu._data_size, len(hdu.data)


def test_forty_single_bit_flips_in_events_are_each_refused_naming_the_table(recording, tmp_path):
    raw = recording.read_bytes()
    lo, hi, n_rows = _events_data_span(recording)
    assert n_rows > 100
    rng = np.random.default_rng(13)
    for k in range(40):
        pos = int(rng.integers(lo, lo + n_rows * 21))   # inside the rows (8+8+4+1 bytes each)
        bad = bytearray(raw)
        bad[pos] ^= 1 << int(rng.integers(8))
        p = tmp_path / f"flip{k}.fits"
        p.write_bytes(bytes(bad))
        with pytest.raises(RecordingError, match=r"table EVENTS: FITS checksum mismatch"):
            load_recording(p, model_from_text)


def _rewrite(src, dst, edit):
    """A well-formed recording (fresh checksums) whose CONFIG or UPLINKS JSON is edited."""
    with fits.open(src) as h:
        cfg = json.loads(h["CONFIG"].data["JSON"][0])
        ups = [(int(c), str(k), json.loads(str(t))) for c, k, t in
               zip(h["UPLINKS"].data["CYCLE"], h["UPLINKS"].data["TYPE"],
                   h["UPLINKS"].data["JSON"])]
        edit(cfg, ups)
        text = json.dumps(cfg)
        h["CONFIG"] = fits.BinTableHDU.from_columns(
            [fits.Column(name="JSON", format=f"{len(text)}A", array=np.array([text]))],
            name="CONFIG")
        jt = [json.dumps(u) for _, _, u in ups]
        w = max(len(t) for t in jt)
        h["UPLINKS"] = fits.BinTableHDU.from_columns([
            fits.Column(name="CYCLE", format="K", array=np.array([c for c, _, _ in ups])),
            fits.Column(name="TYPE", format="16A", array=np.array([k for _, k, _ in ups])),
            fits.Column(name="JSON", format=f"{w}A", array=np.array(jt))], name="UPLINKS")
        h.writeto(dst, overwrite=True, checksum=True)


def _set_par(key, value):
    def edit(cfg, ups):
        lines = ups[0][2]["model"].splitlines()
        lines = [ln for ln in lines if not ln.split()[:1] == [key]] + [f"{key} {value}"]
        ups[0][2]["model"] = "\n".join(lines) + "\n"
    return edit


@pytest.mark.parametrize("edit, pattern", [
    (lambda c, u: c["meta"].update(n_cycles=c["meta"]["n_cycles"] * 10),
     r"CONFIG: n_cycles = \d+ does not match days"),
    (_set_par("F0", "1e300"), r"UPLINKS row 0: uplinked par file: .*field F0: 1e\+300 Hz outside"),
    (_set_par("F1", "1e10"), r"field F1: \|F1\| = 1e\+10 Hz/s above"),
    (_set_par("PEPOCH", "1e30"), r"PEPOCH|UPLINKS row 0"),
    (lambda c, u: u[0][2].update(pulsar="B0531+21"), r"pulsar 'B0531\+21' is not in the doc"),
    (lambda c, u: u[0][2].update(valid_until=u[0][2]["valid_from"]),
     r"UPLINKS row 0: validity window inverted"),
])
def test_bad_load_documents_are_refused(recording, tmp_path, edit, pattern):
    p = tmp_path / "bad.fits"
    _rewrite(recording, p, edit)
    with pytest.raises(RecordingError, match=pattern):
        load_recording(p, model_from_text)


def test_config_that_is_a_list_is_refused(recording, tmp_path):
    p = tmp_path / "list.fits"
    with fits.open(recording) as h:
        h["CONFIG"] = fits.BinTableHDU.from_columns(
            [fits.Column(name="JSON", format="2A", array=np.array(["[]"]))], name="CONFIG")
        h.writeto(p, checksum=True)
    with pytest.raises(RecordingError, match="CONFIG: JSON must be an object"):
        load_recording(p, model_from_text)


def test_untouched_recording_loads(recording):
    rec = load_recording(recording, model_from_text)
    assert rec.meta["n_cycles"] > 0 and len(rec.events) > 0
