"""The flight load document, the uplink codec, named seed streams, one set of defaults, layers."""

import dataclasses
import re
import json

import numpy as np
import pytest

from ephemeris.constants import DAY_S
from ephemeris.timescales import MissionTime
from flightnav import config as fc
from flightnav.load import LoadError, config_from_doc, config_to_doc, decode_uplink, encode_uplink
from sim.scenario.specs import ground_spec, truth_spec


def _odd_config():
    """A configuration with every sub-config off its defaults (so a dropped field shows)."""
    return fc.NavigatorConfig(
        t0=MissionTime(np.int64(851_000_000), 0.25), cycle_s=2000.0,
        filter=fc.FilterConfig(gate_probability=0.99, estimate_srp_scale=True,
                               reject_log_capacity=7, coast_limit_s=3 * DAY_S,
                               direction_error_states=False),
        noise=fc.ProcessNoiseConfig(accel_psd_m2_s3=3e-15, srp_scale_psd_1_s=1e-12),
        dynamics=fc.DynamicsConfig(step_s=1000.0, relativity=False),
        schedule=fc.ScheduleConfig(pulsars=("B1937+21", "J0437-4715"), dwell_s=3e4,
                                   sun_exclusion_deg=45.0),
        timing=fc.TimingConfig(pending_capacity=3))


def test_config_round_trips_through_json_field_by_field():
    """Document -> JSON text -> document -> config equals the config (dataclass equality)."""
    cfg = _odd_config()
    again = config_from_doc(json.loads(json.dumps(config_to_doc(cfg))))
    assert again == cfg
    assert isinstance(again.schedule.pulsars, tuple)


def test_every_config_field_is_in_the_document():
    doc = config_to_doc(fc.NavigatorConfig())
    for f in dataclasses.fields(fc.NavigatorConfig):
        assert f.name in doc
        sub = getattr(fc.NavigatorConfig(), f.name)
        if dataclasses.is_dataclass(sub):
            assert set(doc[f.name]) == {g.name for g in dataclasses.fields(sub)}


def test_unknown_key_is_refused_by_name_and_missing_key_takes_default():
    doc = config_to_doc(fc.NavigatorConfig())
    doc["filter"]["gate_probabilty"] = 0.5            # typo: must not be dropped silently
    with pytest.raises(LoadError, match=r"config\.filter\.gate_probabilty"):
        config_from_doc(doc)
    with pytest.raises(LoadError, match=r"config\.cycle_length"):
        config_from_doc({"cycle_length": 10.0})
    partial = config_to_doc(fc.NavigatorConfig())
    del partial["timing"]["pending_capacity"]
    assert config_from_doc(partial).timing.pending_capacity == fc.TimingConfig().pending_capacity


def test_uplink_codec_refuses_unknown_type_and_round_trips_commands():
    from flightnav.interfaces import Command, GlitchNotice

    for item in (Command(kind=2, pulsar="B1821-24"),
                 GlitchNotice(pulsar="B1937+21", epoch=MissionTime(np.int64(5), 0.5))):
        assert decode_uplink(*encode_uplink(item)) == item
    with pytest.raises(LoadError, match="firmware"):
        decode_uplink("firmware", "{}")


def test_named_streams_equal_numpys_positional_spawn():
    """Reference: numpy's own SeedSequence(seed).spawn(7), the positional streams used before
    the names existed; each named stream must give the same bits as its position."""
    from sim.truth.seeds import STREAMS, stream

    assert sorted(STREAMS.values()) == list(range(len(STREAMS)))     # keys unique
    for seed in (0, 1, 20270101):
        old = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(7)]
        for name, key in STREAMS.items():
            if key < 7:
                assert np.array_equal(stream(seed, name).integers(2**62, size=4),
                                      old[key].integers(2**62, size=4))
    with pytest.raises(KeyError, match="clok"):
        stream(1, "clok")


def test_scenario_defaults_are_the_navigators_defaults():
    """A scenario that sets nothing maps onto the default NavigatorConfig (except t0)."""
    from sim.scenario import schema as scenario
    from sim.scenario.specs import navigator_config

    scn = scenario.loads('[scenario]\nextends = "defaults"\nname = "d"\ndays = 2.0\n[trajectory]\nkind = "static"\n')
    t0 = MissionTime(np.int64(0), 0.0)
    assert navigator_config(scn, t0) == fc.NavigatorConfig(t0=t0)


def test_no_import_cycles_and_no_upward_imports():
    """ast over sim/, hil_stub/, flightnav/, ephemeris/ (tools/import_layers.py)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "import_layers.py"
    spec = importlib.util.spec_from_file_location("import_layers", path)
    layers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(layers)
    assert layers.problems() == []


def _templates_world(counts, seed=1):
    from sim.scenario.schema import load_default
    from sim.truth.world import build_world

    scn = load_default().replace(scenario={"days": 2.0, "seed": seed},
                                 truth={"template_counts": counts})
    return scn, build_world(truth_spec(scn))


def test_ground_templates_reach_the_navigator_through_the_load_document():
    """template_counts = 0: no `templates` key (the default document is unchanged) and the
    navigator's templates are the profiles; N > 0: each pulsar's flight template is the ground
    fold of N photons, from the document alone (JSON round trip), seeded by the scenario seed.
    Reference: the profiles' first Fourier coefficients written out from their von Mises
    components with scipy.special.i0/i1 (|c_1| of a fold of N counts is within 5 / sqrt(N))."""
    from scipy.special import i0e, i1e

    from sim.ground.flight_load import flight_load, make_navigator

    scn0, world0 = _templates_world(0)
    doc0 = json.loads(json.dumps(flight_load(ground_spec(scn0), world0)))
    assert "templates" not in doc0
    scn, world = _templates_world(200_000)
    doc = json.loads(json.dumps(flight_load(ground_spec(scn), world)))
    assert sorted(doc["templates"]) == sorted(scn.schedule.pulsars)
    nav0, nav = make_navigator(doc0), make_navigator(doc)
    n = 4096
    for i, name in enumerate(scn.schedule.pulsars):
        prof = world.pulsars[name].profile
        # c_1 = sum_j w_j e^{-2 pi i mu_j} I1(kappa_j)/I0(kappa_j) (the constant share adds none)
        total = sum(c.weight for c in prof.components) + prof.constant
        c1_ref = sum(c.weight * np.exp(-2j * np.pi * c.centre) * i1e(c.kappa) / i0e(c.kappa)
                     for c in prof.components) / total
        f_flight = nav.toa[i].template.evaluate(np.arange(n) / n)
        c1 = np.fft.rfft(f_flight)[1] / n
        assert abs(c1 - c1_ref) < 5 / np.sqrt(200_000), name
        f_profile = nav0.toa[i].template.evaluate(np.arange(n) / n)
        assert np.max(np.abs(f_flight - f_profile)) > 1e-3, name      # not the profile
        assert np.array_equal(f_flight, make_navigator(doc).toa[i].template.evaluate(
            np.arange(n) / n))
    scn2, world2 = _templates_world(200_000, seed=2)
    other = flight_load(ground_spec(scn2), world2)
    assert other["templates"][scn.schedule.pulsars[0]] != doc["templates"][scn.schedule.pulsars[0]]


def test_bad_templates_in_a_load_document_are_refused_by_name():
    from sim.ground.flight_load import flight_load, make_navigator

    scn, world = _templates_world(0)
    doc = json.loads(json.dumps(flight_load(ground_spec(scn), world)))
    name = scn.schedule.pulsars[0]
    for table, pattern in (({"B0531+21": [1.0] * 16}, r"templates\.B0531\+21: not one of"),
                           ({name: [1.0] * 4}, rf"templates\.{re.escape(name)}: need"),
                           ({name: [float("nan")] * 16}, rf"templates\.{re.escape(name)}: need"),
                           ([1.0], "templates must be a table")):
        with pytest.raises(LoadError, match=pattern):
            make_navigator({**doc, "templates": table})
