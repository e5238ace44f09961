"""Scenario files: every packaged file loads; bad keys and values fail naming the key and file."""

import pytest

from sim.scenario import schema as sc
from sim.scenario.schema import ScenarioError

MINIMAL = """
[scenario]
extends = "defaults"
name = "t"
days = 2.0
[trajectory]
kind = "static"
"""


def test_every_packaged_scenario_loads_and_round_trips():
    names = sc.packaged_names()
    for required in ("cruise_to_mars", "static_1au_x", "static_1au_y", "static_30au_x",
                     "static_30au_y", "short_consistency"):
        assert required in names
    for name in names:
        s = sc.load(name)
        assert s.name == name            # file name and [scenario].name agree
        again = sc.from_dict(s.to_dict(), source="roundtrip")
        assert again.to_dict() == s.to_dict()


def test_default_is_the_papers_case():
    s = sc.load_default()
    assert s.trajectory.kind == "cruise_to_mars"
    assert s.schedule.pulsars == ("B1937+21", "B1821-24", "J0437-4715")
    assert s.schedule.dwell_s == 5.0e4
    assert s.instrument.kind == "focusing" and s.instrument.area_cm2 == 50.0
    # the truth's radiation pressure coefficient is not the one the filter assumes
    assert s.truth.cr != s.filter.cr_apriori


def test_static_cases_positions():
    assert sc.load("static_30au_y").trajectory.position_au == (0.0, 30.0, 0.0)
    assert sc.load("static_1au_x").trajectory.velocity_kms == (30.0, 0.0, 0.0)


def test_minimal_file_takes_defaults():
    s = sc.loads(MINIMAL)
    assert s.schedule.dwell_s == 5.0e4 and s.seed == 0


def test_scenarios_symlink_points_at_the_packaged_files():
    from pathlib import Path
    top = Path(__file__).resolve().parents[1] / "scenarios"
    assert top.is_symlink()
    assert (top / "cruise_to_mars.toml").is_file()


@pytest.mark.parametrize("extra, key", [
    ("[schedule]\ndwell = 100.0\n", "schedule.dwell"),                 # unit missing from key
    ("[schedule]\ndwell_s = -5.0\n", "schedule.dwell_s"),
    ("[schedule]\ndwell_s = \"long\"\n", "schedule.dwell_s"),
    ("[schedule]\npulsars = [\"B1937+21\", \"Vela\"]\n", "schedule.pulsars"),
    ("[instrument]\nkind = \"telescope\"\n", "instrument.kind"),
    ("[filter]\ngate_probability = 1.5\n", "filter.gate_probability"),
    ("[filter]\ninitial_pos_sigma_km = 0\n", "filter.initial_pos_sigma_km"),
    ("[faults]\ninstrument_gaps_days = [[3.0, 1.0]]\n", "faults.instrument_gaps_days"),
    ("[scenario]\nseed = 1.5\n", "scenario.seed"),
])
def test_bad_value_names_key_and_file(extra, key):
    text = MINIMAL.replace("[trajectory]", extra.split("\n", 1)[1] + "[trajectory]") \
        if extra.startswith("[scenario]") else MINIMAL + extra
    with pytest.raises(ScenarioError) as err:
        sc.loads(text, source="bad.toml")
    msg = str(err.value)
    assert "bad.toml" in msg and key in msg


def test_unknown_section_and_missing_required():
    with pytest.raises(ScenarioError, match=r"unknown section \[trajectroy\]"):
        sc.loads(MINIMAL + "[trajectroy]\nkind='static'\n")
    with pytest.raises(ScenarioError, match=r"scenario\.days: required key missing"):
        sc.loads('[scenario]\nextends = "defaults"\nname = "x"\n[trajectory]\nkind = "static"\n')


def test_bare_key_above_the_tables_is_named_and_extends_is_pointed_to_its_section():
    # what a user writes first when told "extends = ..." without the section
    with pytest.raises(ScenarioError, match=r"key 'extends' outside any section; it belongs in "
                                            r"\[scenario\]"):
        sc.loads('extends = "cruise_to_mars"\n[scenario]\ndays = 1.0\n', source="bad.toml")
    with pytest.raises(ScenarioError, match=r"bad.toml: key 'seed' outside any section; known"):
        sc.loads('seed = 3\n' + MINIMAL, source="bad.toml")


def test_file_errors(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[scenario\nname=1\n")
    with pytest.raises(ScenarioError, match="broken.toml: not valid TOML"):
        sc.load(bad)
    with pytest.raises(ScenarioError, match="no such scenario"):
        sc.load(tmp_path / "missing.toml")
    typo = tmp_path / "typo.toml"
    typo.write_text(MINIMAL + "[instrument]\narea_cm = 50.0\n")
    with pytest.raises(ScenarioError, match=r"typo\.toml: unknown key instrument\.area_cm "):
        sc.load(typo)


def test_replace_validates():
    s = sc.load("short_consistency")
    assert s.replace(scenario={"seed": 7}).seed == 7
    with pytest.raises(ScenarioError, match="scenario.seed"):
        s.replace(scenario={"seed": -1})


def test_manoeuvres_parse_and_validate():
    s = sc.loads(MINIMAL + "[[truth.manoeuvres]]\nday = 1.0\ndv_mps = [0.1, 0.0, -0.2]\n")
    assert s.truth.manoeuvres == ((1.0, (0.1, 0.0, -0.2)),)
    assert sc.from_dict(s.to_dict()).truth.manoeuvres == s.truth.manoeuvres
    with pytest.raises(ScenarioError, match=r"truth\.manoeuvres\[0\]"):
        sc.loads(MINIMAL + "[[truth.manoeuvres]]\nday = 1.0\ndv = [0.1, 0.0, -0.2]\n")
    with pytest.raises(ScenarioError, match=r"truth\.manoeuvres: manoeuvre at day 5"):
        sc.loads(MINIMAL + "[[truth.manoeuvres]]\nday = 5.0\ndv_mps = [0.1, 0.0, -0.2]\n")


def test_commands_parse_and_validate():
    s = sc.loads(MINIMAL + '[[uploads.commands]]\nday = 1.0\ncommand = "skip_pulsar"\n'
                 'pulsar = "B1821-24"\n')
    assert s.uploads.commands == ((1.0, "skip_pulsar", "B1821-24"),)
    assert sc.from_dict(s.to_dict()).uploads.commands == s.uploads.commands
    with pytest.raises(ScenarioError, match=r"uploads\.commands\[0\]\.command: unknown command"):
        sc.loads(MINIMAL + '[[uploads.commands]]\nday = 1.0\ncommand = "self_destruct"\n')


def test_timeline_spacing_must_be_a_whole_number_of_cycles():
    """output.timeline_every_s is refused unless it is a whole number of navigator cycles
    (short_consistency: filter.cycle_s = 2000 s)."""
    from sim.scenario import load

    scn = load("short_consistency")
    assert scn.filter.cycle_s == 2000.0
    assert scn.replace(output={"timeline_every_s": 4000.0}).output.timeline_every_s == 4000.0
    with pytest.raises(ScenarioError, match="timeline_every_s: 3000.0 s is not a whole number"):
        scn.replace(output={"timeline_every_s": 3000.0})
