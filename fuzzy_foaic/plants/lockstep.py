"""The plants of a batch: every world's MuJoCo truth and Pinocchio inner loop, a period at a time.

:class:`PlantBatch` holds one :class:`~fuzzy_foaic.plants.base.Plant` per world (built as a
single run builds it: the same model, the same start) and steps the worlds it is given per
control period. The per-world work that is calls into MuJoCo and Pinocchio stays per world (one
``mj_step(m, d, substeps)`` each, cheap C calls); the arithmetic between them runs as array
operations over the worlds where the plant's hot path allows it (:mod:`fuzzy_foaic.plants.vector`),
and through the plant's own methods otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..scenario import Scenario
from .base import Plant, make_plant


class PlantBatch:
    """Plants of many worlds, stepped together (module docstring).

    Args:
        scenarios: one validated scenario per world.
    """

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        self.plants: list[Plant] = [make_plant(sc) for sc in scenarios]
        self.x_r = np.array([p.reference_position for p in self.plants])
        """Each world's reference ``x_r`` [m along its normal]."""

    def __len__(self) -> int:
        return len(self.plants)

    def rest_force(self, i: int) -> float:
        """World ``i``'s wrist reading at rest, before the first period [N] (what a tare zeroes)."""
        return self.plants[i].observed_force()

    def last_command(self, i: int) -> float:
        """The tip command world ``i`` was sent last [m along n] (its ``x_r`` before the first)."""
        return self.plants[i].x_c

    def observe(self, worlds: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f_e, x, f_raw)`` of ``worlds``: the true normal contact force [N], the tip's position
        along the normal from the true surface [m] and the wrist sensor's normal force [N] (tool
        weight and inertia removed, before noise and the sensor stages)."""
        plants = self.plants
        f_e = np.array([plants[i].contact_force() for i in worlds])
        x = np.array([plants[i].tip_normal_position() for i in worlds])
        f_raw = np.array([plants[i].observed_force() for i in worlds])
        return f_e, x, f_raw

    def diverged(self, i: int) -> bool:
        return self.plants[i].diverged()

    def command(self, worlds: Sequence[int], x_c: np.ndarray) -> list[int]:
        """The inner loop of ``worlds`` towards their tip commands ``x_c`` [m along n]; returns
        the worlds whose joint torque is beyond MuJoCo's limit or not finite."""
        bad = []
        for i, xc in zip(worlds, x_c.tolist()):
            plant = self.plants[i]
            plant.command(xc)
            if not plant.command_is_finite():
                bad.append(i)
        return bad

    def advance(self, worlds: Sequence[int]) -> None:
        """The physics of ``worlds`` over one control period."""
        for i in worlds:
            self.plants[i].advance()

    def path_metrics(self, i: int, t: np.ndarray, contact_stage_s: float) -> dict:
        return self.plants[i].path_metrics(t, contact_stage_s)

    def warnings(self, i: int) -> dict[str, int]:
        return self.plants[i].warnings()
