"""Test-suite set-up: offline astropy before anything else touches it."""

from ephemeris.offline import configure_astropy

configure_astropy()

import pytest  # noqa: E402

import flightnav.navigator  # noqa: E402


@pytest.fixture(autouse=True)
def _strict_navigator(monkeypatch):
    """Strict mode on for every navigator a test builds: the executive's last-line-of-defence
    handler re-raises, so that a programming error fails the test instead of being counted."""
    monkeypatch.setattr(flightnav.navigator, "STRICT_DEFAULT", True)


class NoEvents:
    """An event source that delivers nothing (a navigator stepped without photons)."""

    def read_events(self, out):
        return 0


@pytest.fixture(scope="session")
def short_load_doc():
    """The flight load document of `short_consistency` over 2 days, through its JSON round trip
    (what a navigator is built from, live or in replay)."""
    import json

    from sim.ground.flight_load import flight_load
    from sim.scenario import schema as scenario
    from sim.scenario.specs import ground_spec, truth_spec
    from sim.truth.world import build_world

    scn = scenario.load("short_consistency").replace(scenario={"days": 2.0})
    return json.loads(json.dumps(flight_load(ground_spec(scn), build_world(truth_spec(scn)))))
