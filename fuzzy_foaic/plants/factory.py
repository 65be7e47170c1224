"""Which plant a scenario's ``plant.model`` names, and building it."""

from __future__ import annotations

from pathlib import Path

from ..scenario import Scenario
from .arm import ArmPlant, PandaPlant, UR5Plant
from .base import Plant
from .onedof import OneDofPlant

PLANT_TYPES: dict[str, type[Plant]] = {
    "onedof": OneDofPlant,
    "puma560": ArmPlant,
    "ur5": UR5Plant,
    "panda": PandaPlant,
}


def mujoco_model_file(scenario: Scenario) -> Path:
    """The MuJoCo model file of the scenario's plant."""
    return PLANT_TYPES[scenario.plant.model].model_files(scenario)[0]


def make_plant(scenario: Scenario, shared_data: bool = False) -> Plant:
    """The scenario's plant at rest; ``shared_data``: a world of a batch (:attr:`Plant.shares_data`)."""
    return PLANT_TYPES[scenario.plant.model](scenario, shared_data)
