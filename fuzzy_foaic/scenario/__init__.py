"""Scenarios: TOML files validated on load into frozen dataclasses (:mod:`.schema`)."""

from .errors import check_input_path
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
    "check_input_path",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
    "scenario_parameters",
    "with_override",
]
