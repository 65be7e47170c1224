"""The physics interface of a batch group: what :class:`~fuzzy_foaic.plants.world_group.VectorGroup` asks of the simulators.

A group's worlds share one plant kind and one MuJoCo model structure
(:func:`~fuzzy_foaic.plants.world_group.group_key`). Between its array arithmetic (the wrist reading, the
IK's damped solve, the PD, the friction's aim) the group reads the worlds' sensors, sites and
joints, asks the controller's model for the computed torque and the IK frame's kinematics, writes
the per-period model fields and steps every world of the period. :class:`Physics` is that set of
operations; two providers serve it:

- :class:`~fuzzy_foaic.plants.physics.BatchPhysics` (the ``mujoco`` backend): MuJoCo's batch API on
  the CPU, float64, and Pinocchio world by world for the controller's model;
- :class:`~fuzzy_foaic.plants.warp.WarpPhysics` (the ``warp`` backend): MuJoCo Warp on a device,
  float32, the controller's model on the device too.

Rows are the group's world indices, an ascending integer array ``rows``; ``n``
below is their count. Every returned array is float64 and may be a view the next call refreshes:
the group copies what it keeps.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .base import Plant


def row_selector(rows: np.ndarray, n: int) -> np.ndarray | slice:
    """``rows`` (ascending indices into arrays of ``n`` entries), or where they are all ``n`` the slice
    of them all: an index that reads such arrays as views instead of gathering them."""
    return slice(None) if len(rows) == n and rows[0] == 0 and rows[-1] == n - 1 else rows


@runtime_checkable
class Physics(Protocol):
    """The operations a batch group calls on its physics (module docstring).

    The model fields written each control period are writable ``(worlds, ...)`` arrays, read by the
    next :meth:`step`: :attr:`solref`, and the friction actuators' :attr:`gear`, :attr:`bias` and
    :attr:`range` (:class:`~fuzzy_foaic.plants.friction.TipFriction`; of 0 actuators where the
    group's plants have no friction model).
    """

    time: np.ndarray
    """Each world's physics clock (worlds,) [s], float64, after the last :meth:`step`."""
    solref: np.ndarray
    """The surface geom's ``solref`` (worlds, 2): ``(-k_e s, -d_e s)``, held over the next period."""
    gear: np.ndarray
    """The friction actuators' directions (worlds, 4, 3) [world]."""
    bias: np.ndarray
    """The friction actuators' dampers (worlds, 4) [N s/m] (``biasprm[2]``)."""
    range: np.ndarray
    """The friction actuators' force limits (worlds, 4, 2) [N]."""

    def load(self, j: int, p: Plant) -> None:
        """World ``j`` takes the plant ``p`` at rest (its next run): its model's values and its state."""

    def step(self, rows: np.ndarray, tau: np.ndarray) -> None:
        """``tau`` (n, nv) [N m or N] as the motors' controls, then one control period of ``rows``
        (the plant's ``substeps`` physics steps, the model fields written before held over it); the
        other worlds keep their state."""

    def sensor_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The worlds' sensor data (n, nsensordata), the sensor site's rotation (n, 9, row-major) and
        the tip's position (n, 3) [m, world]."""

    def friction_forces(self, rows: np.ndarray) -> np.ndarray:
        """The friction actuators' forces (n, 4) [N]."""

    def joint_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The worlds' ``qpos`` and ``qvel`` (n, nv) [rad or m, rad/s or m/s]."""

    def tip_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip's position (n, 3) [m, world] and its tool axis' world-x component (n,)."""

    def inverse_dynamics(self, rows: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """The controller model's ``M(q) a + C(q, v) v + g(q)`` (n, nv) [N m or N] at each world's state
        (:meth:`joint_state`) for the joint accelerations ``a_cmd`` (n, nv) [rad/s^2 or m/s^2]."""

    def frame_kinematics(self, rows: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The IK frame's placement (n, 4, 4) [m, world] and its ``LOCAL`` Jacobian (n, 6, nv) on the
        controller's model at the joint positions ``q`` (n, nv) [rad] (the arms only)."""

    def tip_jacobians(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The tip frame's translational Jacobian (n, 3, nv) [world axes] on the controller's model at
        the joint positions ``q`` (n, nv) (the force feed-forward's, :meth:`Plant.tip_jacobian`)."""

    def contact_force(self, rows: np.ndarray) -> np.ndarray:
        """The surface's normal contact force (n,) [N] after the last :meth:`step`."""

    def tip_velocity(self, rows: np.ndarray) -> np.ndarray:
        """The tip's linear velocity (n, 3) [m/s, world] after the last :meth:`step` (what the
        friction's aim reads)."""

    def warnings(self, j: int) -> dict[str, int]:
        """World ``j``'s MuJoCo warnings so far, by name (:meth:`Plant.warnings`)."""

    def faults(self, rows: np.ndarray) -> dict[int, str]:
        """The positions in ``rows`` of the worlds the provider can no longer step faithfully, with
        why (a stop reason's words); empty where none."""
