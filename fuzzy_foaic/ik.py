"""Differential inverse kinematics by damped least squares (Pinocchio).

The outer loop commands a Cartesian tip pose; the joint references follow it by

    dq = J^T (J J^T + lambda^2 I)^-1 e,   e = [p_d - p(q); log3(R_d R(q)^T)]

with ``J`` the tip frame's 6 x 6 Jacobian in the world-aligned frame
(``LOCAL_WORLD_ALIGNED``), iterated from the previous reference (warm start):
a few iterations per 4 ms period converge, as the target moves little.
Kinematics do not depend on masses, so the (mass-scaled) controller model
gives the same answer as the true one.
"""

from __future__ import annotations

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
        self, model: pin.Model, frame: str, damping: float = 1e-3, iterations: int = 5, tolerance: float = 1e-10
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.frame_id = model.getFrameId(frame)
        if self.frame_id >= model.nframes:
            raise ValueError(f"frame = {frame!r} is not in the model")
        self.lambda2 = damping * damping
        self.iterations = iterations
        self.tolerance = tolerance
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self._eye = np.eye(6)
        self.last_error = np.inf

    def frame_pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id]

    def solve(self, target: pin.SE3, q0: np.ndarray) -> np.ndarray:
        """Joint positions putting the frame at ``target`` (world), starting from ``q0``."""
        q = np.array(q0, dtype=float)
        model, data, fid = self.model, self.data, self.frame_id
        err = np.zeros(6)
        for _ in range(self.iterations):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[fid]
            err[:3] = target.translation - current.translation
            err[3:] = pin.log3(target.rotation @ current.rotation.T)
            self.last_error = float(np.linalg.norm(err))
            if self.last_error < self.tolerance:
                break
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            q += jac.T @ np.linalg.solve(jac @ jac.T + self.lambda2 * self._eye, err)
        return np.clip(q, self.lower, self.upper)
