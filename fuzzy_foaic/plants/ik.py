"""Differential inverse kinematics by damped least squares (Pinocchio).

The outer loop commands a Cartesian tip pose; the joint references follow it by

    dq = J^T (J J^T + lambda^2 I)^-1 e,   e = [p_d - p(q); log3(R_d R(q)^T)]

with ``J`` the tip frame's 6 x n Jacobian in the world-aligned frame
(``LOCAL_WORLD_ALIGNED``), iterated from the previous reference (warm start):
one iteration per 4 ms period suffices, as the target moves little.

With ``axis_only`` the orientation task is the tool AXIS only (the frame's z,
e.g. a ball-tipped polishing tool, symmetric about it): the rotation error is
``z x z_d`` and the angular rows of ``J`` are projected off the axis, so the
roll about the tool axis is left free (a 5-D task).
Kinematics do not depend on masses, so the (mass-scaled) controller model
gives the same answer as the true one.
"""

from __future__ import annotations

import eigenpy
import numpy as np
import pinocchio as pin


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
        self.last_error = np.inf

    def solve(self, position: np.ndarray, rotation: np.ndarray, q0: np.ndarray, clip: bool = True) -> np.ndarray:
        """Joint positions putting the frame at ``position`` (3,) [m] with ``rotation`` (3, 3),
        both in the world frame, starting from ``q0``; ``clip`` every step to the joint limits."""
        q = np.array(q0, dtype=float)
        model, data, fid = self.model, self.data, self.frame_id
        err = self._err
        for _ in range(self.iterations):
            pin.computeJointJacobians(model, data, q)  # also the forward kinematics
            current = pin.updateFramePlacement(model, data, fid)
            np.subtract(position, current.translation, out=err[:3])
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            if self.axis_only:
                z = current.rotation[:, 2]
                zx, zy, zz = z.tolist()
                dx, dy, dz = rotation[:, 2].tolist()
                err[3] = zy * dz - zz * dy  # z x z_d (np.cross costs ~20x more at this size)
                err[4] = zz * dx - zx * dz
                err[5] = zx * dy - zy * dx
                ang = jac[3:]
                ang -= z[:, None] * (z @ ang)[None, :]  # no task about the tool axis
            else:
                err[3:] = pin.log3(rotation @ current.rotation.T)
            self.last_error = float(np.sqrt(err @ err))
            if self.last_error < self.tolerance:
                break
            # Eigen's LLT: numpy.linalg.solve costs several times more on a 6 x 6
            q += jac.T @ eigenpy.LLT(jac @ jac.T + self._damping_eye).solve(err)
            if clip:  # projected steps: a redundant arm stays inside its limits
                np.clip(q, self.lower, self.upper, out=q)
        return q
