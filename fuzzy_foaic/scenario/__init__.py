"""Scenarios: TOML files validated on load into frozen dataclasses (:mod:`.schema`)."""

from .schema import (
    FORCE_PROFILES,
    PLANTS,
    ForceParams,
    PathParams,
    PlantParams,
    Scenario,
    ScenarioError,
    SensorParams,
    SurfaceParams,
    SweepParams,
    TimingParams,
    load_scenario,
    parse_override,
    scenario_from_dict,
    scenario_parameters,
    with_override,
)

__all__ = [
    "FORCE_PROFILES",
    "PLANTS",
    "ForceParams",
    "PathParams",
    "PlantParams",
    "Scenario",
    "ScenarioError",
    "SensorParams",
    "SurfaceParams",
    "SweepParams",
    "TimingParams",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
    "scenario_parameters",
    "with_override",
]
