"""The plants: MuJoCo simulates, Pinocchio (built from the same MJCF) is the controller's model."""

from .arm import ArmPlant
from .base import Plant
from .factory import PLANT_TYPES, make_plant, mujoco_model_file
from .models import model_path
from .onedof import OneDofPlant

__all__ = ["PLANT_TYPES", "ArmPlant", "OneDofPlant", "Plant", "make_plant", "model_path", "mujoco_model_file"]
