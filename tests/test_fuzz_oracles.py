"""The fuzz benchmark's oracles can see a wrong answer (`benchmarks/fuzzing/`).

Each oracle is handed a deliberately wrong reader or model (a term dropped, a unit forgotten, a
value overwritten) and must call its output silently_wrong, and the real code on the unmutated
input must pass it. Truths: PINT (par phases, .tim reading), astropy (event and orbit times),
physical bounds and finite differences (orbits, OEM), tomllib (scenarios), the sender's own
bytes (packets).
"""

import dataclasses
import subprocess
import sys
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.fuzzing import (checkpoint, events, oem, orbit, packets, par,  # noqa: E402
                                scenarios, tim)
from ephemeris.timing_model import TimingModel  # noqa: E402
from sim.formats.ogip_events import read_events  # noqa: E402
from sim.formats.oem import read_oem  # noqa: E402
from sim.formats.orbit import read_orbit  # noqa: E402
from sim.formats.tim import read_tim  # noqa: E402
from sim.scenario import schema as scenario_schema  # noqa: E402


class WithoutF1(TimingModel):
    """A timing model that drops the F1 term of the phase (a wrong model PINT must expose)."""

    def __init__(self, par_file):
        super().__init__(par_file)
        if len(self._c) > 1:
            self._c[1] = (0.0, 0.0)


class NaNPhase(TimingModel):
    def phase(self, t):
        k, f = super().phase(t)
        return k, f * np.nan


class CommentSensitive(TimingModel):
    """Phase moved by F0's line number in the file (a comment line added above then matters)."""

    def phase(self, t):
        k, f = super().phase(t)
        return k, f + 1e-9 * self.par.entry("F0").line


def test_pint_sees_a_phase_without_f1_and_agrees_with_ours(tmp_path):
    texts = [t for t in par.base_texts() if "F1 " in t][:3]
    from sim.truth.pint_offline import setup_pint_offline

    setup_pint_offline()
    for text in texts:
        k, f, _ = par.model_phase(text)
        assert par.pint_compare(text, k, f)[0] == "agree"
        k, f, _ = par.model_phase(text, WithoutF1)
        assert par.pint_compare(text, k, f)[0] == "disagree"


def test_par_oracles_flag_nan_phases_and_comment_sensitivity():
    t = par.fuzz_par(60, np.random.default_rng(1), pint_fraction=0.0, model_class=NaNPhase)
    assert t.counts["silently_wrong"] > 0 and t.counts["ran_ok"] == 0
    text = par.base_texts()[0]
    k, f, absolute = par.model_phase(text)
    assert par.check_invariants(text, k, f, absolute) is None
    bad = par.check_invariants(text, k, f, absolute, CommentSensitive)
    assert bad is not None and bad[0] == "silently_wrong"


def test_par_f0_invariant_sees_a_model_that_ignores_f0_edits():
    class FrozenF0(TimingModel):
        def __init__(self, par_file):
            super().__init__(par_file)
            self._c[0] = (205.5, 0.0)            # F0 fixed whatever the file says

    text = next(t for t in par.base_texts() if "J0030+0451" in t.split("\n", 1)[0])
    k, f, absolute = par.model_phase(text, FrozenF0)
    assert par.check_invariants(text, k, f, absolute, FrozenF0)[0] == "silently_wrong"


def test_event_oracle_agrees_with_the_reader_and_sees_a_dropped_term(tmp_path):
    def late_by_1ms(path):
        ev = read_events(path)
        return dataclasses.replace(ev, times=ev.times + 1e-3)

    for raw in events.base_files():
        path = tmp_path / "e.fits"
        path.write_bytes(raw)
        assert events.judge(path, raw) == ("ran_ok", "")
        assert events.judge(path, raw, late_by_1ms)[0] == "silently_wrong"


def test_orbit_oracle_sees_kilometres_read_as_metres(tmp_path):
    def km_as_m(path):
        o = read_orbit(path)
        return type(o)(o.path, o.kind, o.timesys, o.times, o.r_gcrs_m / 1e3)

    for raw in orbit.base_files():
        path = tmp_path / "o.fits"
        path.write_bytes(raw)
        assert orbit.judge(path, raw) == ("ran_ok", "")
        assert orbit.judge(path, raw, km_as_m)[0] == "silently_wrong"


def test_oem_oracle_sees_velocities_left_in_km_per_s(tmp_path):
    def velocity_in_kms(path):
        t, xv, cov = read_oem(path)
        xv = xv.copy()
        xv[:, 3:] /= 1e3
        return t, xv, cov

    path = tmp_path / "b.oem"
    path.write_text(oem.base_text(tmp_path))
    assert oem.judge(path) == ("ran_ok", "")
    assert oem.judge(path, velocity_in_kms)[0] == "silently_wrong"


def test_tim_oracle_sees_a_reader_that_rounds_the_mjd(tmp_path):
    def rounded(path):
        return [dataclasses.replace(t, mjd=round(t.mjd, 6)) for t in read_tim(path)]

    recs, when = tim.toa_records(np.random.default_rng(3), 5)
    path = tmp_path / "a.tim"
    from sim.formats.tim import write_tim

    write_tim(path, recs)
    text = path.read_text()
    assert tim.judge(path, text, when, False, read_tim)[0] == "ran_ok"
    assert tim.judge(path, text, when, False, rounded)[0] == "silently_wrong"


def test_scenario_oracle_sees_a_dropped_value():
    def seed_dropped(text, source="<string>"):
        s = scenario_schema.loads(text, source=source)
        return s.replace(scenario={"seed": 1})

    base = scenarios.base_texts()[0]
    lines = base.splitlines()
    i = next(j for j, ln in enumerate(lines) if ln.startswith("seed"))
    lines[i] = "seed = 12345"
    edited = "\n".join(lines) + "\n"
    assert scenarios.dropped_values(edited, scenario_schema.loads(edited).to_dict()) == ""
    assert "seed" in scenarios.dropped_values(edited, seed_dropped(edited).to_dict())
    t = scenarios.fuzz_scenarios(90, np.random.default_rng(2))
    assert t.counts["wrong_refusal"] == 0      # equivalent edits: none refused


def test_checkpoint_oracle_states():
    nav, blob = checkpoint.navigator_and_blob(3)
    from flightnav import checkpoint as ck

    _, state = ck.decode(blob, nav.n_filter, nav.pulsar_names, nav.config)
    n, m = nav.n_filter, len(nav.pulsar_names)
    assert checkpoint.invalid_reason(state, n, m) == ""
    for key, value in (("k", -5), ("k_state", 10**6), ("n_accepted", -1), ("nis", -1.0)):
        assert checkpoint.invalid_reason(dict(state, **{key: value}), n, m) != ""
    assert checkpoint.invalid_reason(dict(state, x=[float("nan")] * n), n, m) != ""
    not_pd = list(state["P"])
    not_pd[0] = -1.0
    assert checkpoint.invalid_reason(dict(state, P=not_pd), n, m) != ""
    # the review's contents (a sigma no filter holds, a fault that is no text, a short table)
    for f in (1e300, 1e-300):
        assert checkpoint.invalid_reason(dict(state, P=[f * v for v in state["P"]]), n, m) != ""
    assert checkpoint.invalid_reason(dict(state, last_fault={"a": 1}), n, m) != ""
    short = dict(state, timing=dict(state["timing"], model=[]))
    assert checkpoint.invalid_reason(short, n, m) != ""
    assert checkpoint.invalid_reason(dict(state, nis=float("nan")), n, m) == ""
    # the resealed blob is what the navigator accepts when the contents are unchanged
    assert nav.restore(checkpoint.reseal(blob, state)) == ck.CheckpointStatus.OK


def test_packet_oracle_sees_a_decoder_that_changes_an_energy():
    from hil_stub.event_packets import decode_events

    def off_by_one_ev(pkt, buf):
        got = decode_events(pkt, buf)
        if got > 0:
            buf["energy_kev"][0] += 1e-3
        return got

    t = packets.fuzz_packets(50, np.random.default_rng(4), off_by_one_ev)
    assert t.counts["silently_wrong"] > 0 and t.counts["ran_ok"] == 0


@pytest.mark.slow
def test_quick_benchmark_runs_and_counts_every_class():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks/fuzz.py"), "--quick", "--json"],
                         capture_output=True, text=True, timeout=600, check=True)
    result = json.loads(out.stdout)
    for name in ("par", "packets", "scenarios", "tim", "oem", "events", "orbits", "checkpoints",
                 "oem_segments", "phases", "template", "compare", "truth_oem", "phases_fermi"):
        assert result[name]["inputs"] > 0
    assert result["total"]["inputs"] == sum(r["inputs"] for k, r in result.items()
                                            if isinstance(r, dict) and k != "total")
