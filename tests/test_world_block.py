"""summary.json's `world` block says what the truth was made of.

Independent reference: the block is written from the run's specs; these tests build the world
itself (`sim.truth.world.build_world`) and check each statement of the block against what the
built world holds (its mismatch realisation, its gravity bodies, its extra transfer delay, its
clock's type), so a block that names the wrong world fails.
"""

import pytest

from sim.analysis.world_block import world_block
from sim.scenario import schema as scenario
from sim.scenario.specs import ground_spec, truth_spec
from sim.truth.world import build_world


def _block_and_world(name):
    scn = scenario.load(name).replace(scenario={"days": 2.0})
    tspec = truth_spec(scn)
    return world_block(tspec, ground_spec(scn)), build_world(tspec)


@pytest.mark.parametrize("name", ["cruise_to_mars", "short_consistency", "cruise_to_mars_uso"])
def test_the_block_states_the_world_the_run_built(name):
    block, world = _block_and_world(name)
    assert block["kind"] == ("realistic" if world.mismatch is not None else "idealised")
    # offsets on the truth's bodies <=> the truth's gravity is not plain DE421
    assert ("offsets" in block["ephemeris"]) == (world.truth_positions is not None)
    assert ("Jupiter" in block["light_time"]) == (world.extra_transfer_s is not None)
    named_class = type(world.clock).__name__ == "PowerLawClock"
    assert block["clock"]["truth"].startswith("named class") == named_class
    # what the flight shares with the truth is listed whatever the world
    assert any("light time" in s for s in block["shared_with_flight"])


def test_the_default_cruise_is_the_realistic_world():
    block, _ = _block_and_world("cruise_to_mars")
    assert block["kind"] == "realistic" and "PINT" in block["phase_model"]
    assert block["uploads"] == "fitted on the ground to simulated TOAs"
