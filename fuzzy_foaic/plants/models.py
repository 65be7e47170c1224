"""Model loading: the MJCF files of ``models/`` and Pinocchio's mass-scaled copy of an arm.

One model file is the single source of truth for MuJoCo (the plant's physics) and Pinocchio (the
controller's model, with every mass scaled by ``plant.model_mass_scale``).
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin

from ..assets import models_dir
from ..scenario import ScenarioError


def model_path(file_name: str) -> Path:
    """Path of a model file in ``models/``; a clear error if it is missing."""
    path = models_dir() / file_name
    if not path.is_file():
        raise ScenarioError(f"plant.model: model file {path} not found")
    return path


def scaled_pinocchio_model(path: Path, mass_scale: float) -> pin.Model:
    """Pinocchio's model of the MJCF with every body's mass and inertia times ``mass_scale``."""
    model = pin.buildModelFromMJCF(str(path))
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(mass_scale * inertia.mass, inertia.lever.copy(), mass_scale * inertia.inertia)
    return model
