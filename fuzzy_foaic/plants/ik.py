"""Differential inverse kinematics by damped least squares (Pinocchio).

The outer loop commands a Cartesian tip pose; the joint references follow it by

    dq = J^T (J J^T + lambda^2 I)^-1 e,   e = [p_d - p(q); log3(R_d R(q)^T)]

with ``J`` the tip frame's 6 x n Jacobian in the world-aligned frame
(``LOCAL_WORLD_ALIGNED``), iterated from the previous reference (warm start):
one iteration per 4 ms period suffices, as the target moves little.

With ``axis_only`` the orientation task is the tool AXIS only (the frame's z,
e.g. a ball-tipped polishing tool, symmetric about it): the rotation error is
``z x z_d`` and the roll about the tool axis is left free, a 5-D task written
in the tool frame (``LOCAL``): the position rows and the angular x, y rows of
the local Jacobian, with ``e = [R^T (p_d - p); (e_z x R^T z_d)_xy]``. Damped
least squares is invariant under a rotation of the task space, so this is the
world-frame task with the angular rows projected off the axis, in 5 rows.
Kinematics do not depend on masses, so the (mass-scaled) controller model
gives the same answer as the true one.
"""

from __future__ import annotations

import eigenpy
import numpy as np
import pinocchio as pin

from .ik_step import damped_axis_steps


class DampedLeastSquaresIK:
    """Tip pose -> joint positions for a Pinocchio model.

    Args:
        model: Pinocchio model.
        frame: name of the tip frame (an MJCF site).
        damping: ``lambda`` [m or rad], small (1e-3).
        iterations: maximum iterations per call.
        tolerance: stop when ``|e| <`` this [m, rad].
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str,
        damping: float = 1e-3,
        iterations: int = 5,
        tolerance: float = 1e-10,
        axis_only: bool = False,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.frame_id = model.getFrameId(frame)
        if self.frame_id >= model.nframes:
            raise ValueError(f"frame = {frame!r} is not in the model")
        self.axis_only = axis_only
        self.lambda2 = damping * damping
        self.iterations = iterations
        self.tolerance = tolerance
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self._damping_eye = self.lambda2 * np.eye(6)
        self._err = np.zeros(6)
        # the tool-axis step's arguments, a stack of one world (plants.ik_step)
        self._pose, self._jac = np.zeros((1, 4, 4)), np.zeros((1, 6, model.nv))
        self._target, self._axis, self._error = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)
        self._lambda2, self._tolerance = np.full(1, self.lambda2), np.full(1, tolerance)
        self.last_error = np.inf

    def solve(self, position: np.ndarray, rotation: np.ndarray, q0: np.ndarray, clip: bool = True) -> np.ndarray:
        """Joint positions putting the frame at ``position`` (3,) [m] with ``rotation`` (3, 3),
        both in the world frame, starting from ``q0``; ``clip`` every step to the joint limits."""
        q = np.array(q0, dtype=float)
        if self.axis_only:
            return self._solve_axis(position, rotation[:, 2], q, clip)
        model, data, fid = self.model, self.data, self.frame_id
        err = self._err
        for _ in range(self.iterations):
            pin.computeJointJacobians(model, data, q)  # also the forward kinematics
            current = pin.updateFramePlacement(model, data, fid)
            np.subtract(position, current.translation, out=err[:3])
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            err[3:] = pin.log3(rotation @ current.rotation.T)
            self.last_error = float(np.sqrt(err @ err))
            if self.last_error < self.tolerance:
                break
            # Eigen's LLT: numpy.linalg.solve costs several times more on a 6 x 6
            q += jac.T @ eigenpy.LLT(jac @ jac.T + self._damping_eye).solve(err)
            if clip:  # projected steps: a redundant arm stays inside its limits
                np.clip(q, self.lower, self.upper, out=q)
        return q

    def _solve_axis(self, position: np.ndarray, axis: np.ndarray, q: np.ndarray, clip: bool) -> np.ndarray:
        """The 5-D task (position and tool axis ``axis`` (3,), world frame) in the tool frame: each
        iteration :func:`~fuzzy_foaic.plants.ik_step.damped_axis_steps` on a stack of one world, the
        batched engine's own step."""
        model, data, fid = self.model, self.data, self.frame_id
        pose, jac, error = self._pose, self._jac, self._error
        self._target[0] = position
        self._axis[0] = axis
        lanes = q[None]  # q itself, as a stack of one
        for _ in range(self.iterations):
            pin.computeJointJacobians(model, data, q)  # also the forward kinematics
            pose[0] = pin.updateFramePlacement(model, data, fid).homogeneous
            jac[0] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            damped_axis_steps(pose, jac, self._target, self._axis, self._lambda2, self._tolerance, lanes, error)
            self.last_error = float(error[0])
            if self.last_error < self.tolerance:
                break
            if clip:
                np.clip(q, self.lower, self.upper, out=q)
        return q
