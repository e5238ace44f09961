"""build_navigator's and encode_uplink's refusals, each naming what is wrong (LoadError is an
InputError: the host reports it, flightnav/load.py), beside the good document they come from.

Reference: the load document's documented keys (config, x0, P0, pulsars, templates), the rule
that its pulsars are taken from the catalogue given, that every config section is a table, and
that only the uplink items of flightnav.interfaces encode.
"""

from __future__ import annotations

import copy

import pytest

from ephemeris.onboard import OnboardEphemeris
from ephemeris.pulsars import load_catalogue
from flightnav.load import LoadError, build_navigator, encode_uplink


@pytest.fixture(scope="module")
def world():
    return load_catalogue(), OnboardEphemeris.load_default()


def test_the_good_document_builds(short_load_doc, world):
    cat, eph = world
    nav = build_navigator(copy.deepcopy(short_load_doc), cat, eph)
    assert list(nav.pulsar_names) == list(short_load_doc["pulsars"])


def test_an_unknown_top_key_is_named(short_load_doc, world):
    doc = dict(copy.deepcopy(short_load_doc), zeta=1, alpha=2)
    with pytest.raises(LoadError, match=r"^load document: unknown key alpha$"):
        build_navigator(doc, *world)


def test_a_pulsar_missing_from_the_catalogue_is_named(short_load_doc, world):
    doc = copy.deepcopy(short_load_doc)
    doc["pulsars"] = list(doc["pulsars"]) + ["J9999+9999"]
    cat = {k: v for k, v in world[0].items()}
    with pytest.raises(LoadError, match=r"pulsars: 'J9999\+9999' is not in the catalogue given"):
        build_navigator(doc, cat, world[1])


@pytest.mark.parametrize("section", ["filter", "schedule", "noise"])
def test_a_config_section_that_is_not_a_table_is_named(short_load_doc, world, section):
    doc = copy.deepcopy(short_load_doc)
    doc["config"][section] = [1, 2]
    with pytest.raises(LoadError, match=rf"config\.{section} must be a table, got list"):
        build_navigator(doc, *world)
    doc["config"] = "everything"
    with pytest.raises(LoadError, match=r"must be a table, got str"):
        build_navigator(doc, *world)


def test_an_uplink_of_another_type_does_not_encode():
    for item in (3, "command", {"kind": 1}):
        with pytest.raises(TypeError, match=rf"cannot encode an uplink of type {type(item).__name__}"):
            encode_uplink(item)
