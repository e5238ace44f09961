"""Record files: exact round trip of events and uplinks; the driver ports hand out what was
queued."""

import numpy as np
import pytest
from fakes import random_events

from ephemeris.timescales import MissionTime
from flightnav.interfaces import EVENT_DTYPE, Command, EventSource, GlitchNotice, TimingModelUpload
from flightnav.status import CommandKind
from sim.loop.instrument_driver import QueueEventSource, ReplayDriver, SimDriver
from sim.loop.record import Recorder, RecordingError, load_recording


def _events(rng, n, t0_ns=0):
    return random_events(rng, n, t0_ns, span_ns=10**12)


def test_queue_port_contract():
    rng = np.random.default_rng(1)
    src = QueueEventSource(capacity=16)
    assert isinstance(src, EventSource)
    ev = _events(rng, 50)
    src.push(ev[:30])
    src.push(ev[30:])                     # grows past its initial capacity on the sim side
    out = np.zeros(20, dtype=EVENT_DTYPE)
    got = []
    while True:
        n = src.read_events(out)
        got.append(out[:n].copy())
        if n < len(out):
            break
    assert np.array_equal(np.concatenate(got), ev)
    assert src.read_events(out) == 0


def test_recording_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(2)
    rec = Recorder(model_to_text=lambda m: m)           # a string stands in for a model here
    drv = SimDriver(recorder=rec)
    chunks = {3: _events(rng, 7), 4: _events(rng, 1), 9: _events(rng, 40)}
    for c, ev in chunks.items():
        drv.deliver(c, ev)
    t = MissionTime(np.int64(851_000_000), 0.123456789012345)
    items = [(0, TimingModelUpload("B1937+21", "PSRJ J1939+2134\nF0 641.9\n", t, t + 1.5,
                                   t + 7.776e6)),
             (5, GlitchNotice("B1821-24", t + 1e5)),
             (6, Command(CommandKind.SKIP_PULSAR, "J0437-4715"))]
    for c, it in items:
        rec.add_uplink(c, it)
    rec.set_config({"x0": [1.0e11 / 3, -2.0 / 3], "name": "t"}, scenario="t", seed=4, n_cycles=10)
    path = tmp_path / "r.fits"
    rec.save(path)
    back = load_recording(path, model_from_text=lambda s: s, check_contents=False)
    assert back.config == {"x0": [1.0e11 / 3, -2.0 / 3], "name": "t"}
    assert back.meta["seed"] == 4
    want = np.concatenate(list(chunks.values()))
    assert np.array_equal(back.events, want)
    assert back.events.dtype == EVENT_DTYPE
    assert list(back.event_cycles) == [3] * 7 + [4] + [9] * 40
    for (c0, a), (c1, b) in zip(items, back.uplinks):
        assert c0 == c1 and type(a) is type(b)
    up = back.uplinks[0][1]
    assert up.model == items[0][1].model
    assert up.fit_epoch.sec == t.sec and up.fit_epoch.frac == t.frac
    assert (up.valid_until.frac == items[0][1].valid_until.frac)
    # the replay driver offers the same events cycle by cycle
    rd = ReplayDriver(back.event_cycles, back.events)
    out = np.zeros(100, dtype=EVENT_DTYPE)
    for c, ev in chunks.items():
        assert rd.deliver_cycle(c) == len(ev)
        n = rd.read_events(out)
        assert np.array_equal(out[:n], ev)
    assert rd.deliver_cycle(5) == 0


def test_not_a_recording(tmp_path):
    p = tmp_path / "x.fits"
    p.write_text("hello")
    with pytest.raises(RecordingError, match="x.fits"):
        load_recording(p, model_from_text=str)
