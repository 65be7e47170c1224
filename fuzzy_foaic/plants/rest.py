"""A plant's world at rest (:class:`RestState`), and the scene's shared copy that a batch's plants compute it in.

A batch's world lives in the batch (its model values expanded, its state a row): its plant needs
its own MuJoCo model copy and data only to compute where the world starts. The plants of one
compiled scene therefore share one copy of it and one ``MjData`` (:func:`scene_workspace`), each in
turn, and keep what the batch starts from in a :class:`RestState` (:attr:`Plant.shares_data
<fuzzy_foaic.plants.base.Plant.shares_data>`). The workspace is the process's: a process builds
one batch's plants at a time (the bench's parallelism is processes, not threads).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from .warp_model import BATCHABLE

_SCRATCH: dict[int, tuple[mujoco.MjModel, mujoco.MjModel, mujoco.MjData]] = {}
"""One copy of each compiled scene and its ``MjData`` (by the scene's id; the scene kept with them)
that the plants of a batch share while they compute their rest state (:attr:`~fuzzy_foaic.plants.base.Plant.shares_data`)."""


@dataclass(frozen=True)
class RestState:
    """A plant's world at rest, as :meth:`Plant.reset <fuzzy_foaic.plants.base.Plant.reset>` left it: what a batch's row starts from."""

    state: np.ndarray
    """MuJoCo's integration state (``mjSTATE_INTEGRATION``)."""
    fields: dict
    """The plant's model values that may differ between the worlds of one scene: every field of
    :data:`~fuzzy_foaic.plants.warp_model.BATCHABLE` and ``"opt.timestep"`` [s]."""
    contact_force_n: float
    """The surface's normal contact force [N]."""
    tip_velocity: np.ndarray
    """The tip's linear velocity (3,) [m/s, world]."""
    observed_force_n: float
    """The wrist sensor's normal force [N] (what a tare zeroes)."""


def scene_workspace(scene: mujoco.MjModel) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The process's shared copy of the compiled ``scene`` and its ``MjData`` (made on first use),
    the copy's per-world fields (the only ones a plant edits: ``opt.timestep`` and
    :data:`~fuzzy_foaic.plants.warp_model.BATCHABLE`) set back to the scene's."""
    entry = _SCRATCH.get(id(scene))
    if entry is None or entry[0] is not scene:
        if len(_SCRATCH) >= 16:
            _SCRATCH.clear()
        model = copy.copy(scene)
        entry = _SCRATCH[id(scene)] = (scene, model, mujoco.MjData(model))
    else:
        model = entry[1]
        model.opt.timestep = scene.opt.timestep
        for f in BATCHABLE:
            getattr(model, f)[...] = getattr(scene, f)
    return entry[1], entry[2]
