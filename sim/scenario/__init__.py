"""Scenario files: TOML in, a validated, frozen `Scenario` out (`sim.scenario.schema`), with the
key tables, coercion, limits and the generator of docs/scenarios.md."""

from sim.scenario.schema import Scenario, ScenarioError, load

__all__ = ["Scenario", "ScenarioError", "load"]
