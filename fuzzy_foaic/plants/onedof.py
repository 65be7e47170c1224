"""The 1-DOF slider of section 4.2 (``models/onedof.xml``): the joint is the tip's coordinate along the normal."""

from __future__ import annotations

import mujoco
import numpy as np

from .base import Plant


class OneDofPlant(Plant):
    """The 1-DOF slider of section 4.2 (``models/onedof.xml``): the joint is the tip's x."""

    model_file = "onedof.xml"

    def normal_world(self) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0])

    def surface_point_world(self) -> np.ndarray:
        g = self.model.geom(self.surface_geom)
        return np.array([g.pos[0] - g.size[0], 0.0, 0.0])

    def _setup(self) -> None:
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        tip_at_zero = float(d.site_xpos[self.model.site(self.tip_site).id][0])
        self._offset = tip_at_zero - float(self.surface_point[0])
        """Tip normal coordinate at ``q = 0`` [m]: the joint is the tip's x minus this."""

    @property
    def joint_offset_m(self) -> float:
        """The tip's normal coordinate at ``q = 0`` [m]: the joint is the tip's coordinate less it."""
        return self._offset

    def initial_qpos(self, x_start: float) -> np.ndarray:
        return np.array([x_start - self._offset])

    def joint_reference(self, x_c: float, t: float) -> np.ndarray:
        return np.array([x_c - self._offset])
