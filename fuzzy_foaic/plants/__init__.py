"""The plants: MuJoCo simulates, Pinocchio (built from the same MJCF) is the controller's model."""

from .base import PLANT_TYPES, ArmPlant, OneDofPlant, Plant, make_plant, model_path, mujoco_model_file

__all__ = ["PLANT_TYPES", "ArmPlant", "OneDofPlant", "Plant", "make_plant", "model_path", "mujoco_model_file"]
