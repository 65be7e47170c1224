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


_PINOCCHIO_MODELS: dict[tuple[str, int, int], pin.Model] = {}
"""The unscaled Pinocchio model of each MJCF read in this process (keyed by path, size and mtime):
a study's many plants copy it (13 us) instead of parsing the file again (1 ms)."""


def scaled_pinocchio_model(path: Path, mass_scale: float) -> pin.Model:
    """Pinocchio's model of the MJCF with every body's mass and inertia times ``mass_scale``."""
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    parsed = _PINOCCHIO_MODELS.get(key)
    if parsed is None:
        if len(_PINOCCHIO_MODELS) >= 8:
            _PINOCCHIO_MODELS.clear()
        parsed = _PINOCCHIO_MODELS[key] = pin.buildModelFromMJCF(str(path))
    model = pin.Model(parsed)  # a copy: the caller's to scale
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(mass_scale * inertia.mass, inertia.lever.copy(), mass_scale * inertia.inertia)
    return model
