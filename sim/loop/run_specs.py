"""What one closed-loop run is built from: the truth's spec, the ground's spec (with the flight's
configuration), and the few plain figures of the run itself.

`simulate` builds it once from the scenario (`sim.scenario.specs`) and hands each part to its
consumer; nothing below the loop sees the scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

from ephemeris.constants import DAY_S
from flightnav.cycle_grid import cycle_at_s
from sim.ground.spec import GroundSpec
from sim.truth.spec import TruthSpec


@dataclass(frozen=True)
class RunSpecs:
    name: str
    seed: int
    days: float
    timeline_every_s: float        # timeline.csv row spacing (0: every cycle)
    guidance_enabled: bool         # onboard TCMs: summary["arrival"]
    truth: TruthSpec
    ground: GroundSpec
    scenario_doc: dict             # the scenario as a plain dict (what a recording keeps)

    @property
    def n_cycles(self) -> int:
        return cycle_at_s(self.days * DAY_S, self.ground.cycle_s)
