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

import math

import eigenpy
import mujoco
import numpy as np
import pinocchio as pin


def axis_task_error(r, dx, dy, dz, ax, ay, az):
    """The 5-D task's error in the tool frame, ``e = [R^T d; (e_z x R^T a)_xy]`` with ``e_z x v =
    (-v_y, v_x, 0)``: returns ``(e0, e1, e2, d0, d1)`` (the error is ``(e0, e1, e2, -d1, d0)``) for
    ``R`` as its 9 entries row by row, ``d = p_d - p`` [m] and the tool axis ``a``, all in the world
    frame. Plain arithmetic: floats for one world, arrays (one lane per world) for a batch."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    e0 = r00 * dx + r10 * dy + r20 * dz
    e1 = r01 * dx + r11 * dy + r21 * dz
    e2 = r02 * dx + r12 * dy + r22 * dz
    d0 = r00 * ax + r10 * ay + r20 * az
    d1 = r01 * ax + r11 * ay + r21 * az
    return e0, e1, e2, d0, d1


def damped_step(jac: np.ndarray, err: np.ndarray, damping_eye: np.ndarray, gram: np.ndarray, x: np.ndarray,
                dq: np.ndarray) -> None:  # fmt: skip
    """``dq = J^T (J J^T + lambda^2 I)^-1 e`` in MuJoCo's small dense routines (``mju_*``): ``jac``
    (r, nv), ``err`` (r,), ``damping_eye`` = lambda^2 I (r, r); ``gram`` (r, r) and ``x`` (r,) are
    work buffers, ``dq`` (nv,) the output."""
    mujoco.mju_mulMatMatT(gram, jac, jac)
    gram += damping_eye
    mujoco.mju_cholFactor(gram, mujoco.mjMINVAL)  # SPD for damping > 0
    mujoco.mju_cholSolve(x, gram, err)
    mujoco.mju_mulMatTVec(dq, jac, x)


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
        self._damping_eye5 = self.lambda2 * np.eye(5)
        self._err = np.zeros(6)
        self._err5 = np.zeros(5)
        self._jac5 = np.zeros((5, model.nv))
        self._gram = np.zeros((5, 5))
        self._x5 = np.zeros(5)
        self._dq = np.zeros(model.nv)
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
        """The 5-D task (position and tool axis ``axis`` (3,), world frame) in the tool frame.

        Runs once per control period: the 3 x 3 algebra is in plain floats and the damped
        solve ``J^T (J J^T + lambda^2 I)^-1 e`` in MuJoCo's small dense routines (``mju_*``),
        each a fraction of a numpy call's overhead at this size.
        """
        model, data, fid = self.model, self.data, self.frame_id
        px, py, pz = position.tolist()
        ax, ay, az = axis.tolist()
        jac, gram, x, dq, err = self._jac5, self._gram, self._x5, self._dq, self._err5
        for _ in range(self.iterations):
            pin.computeJointJacobians(model, data, q)  # also the forward kinematics
            current = pin.updateFramePlacement(model, data, fid)
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = current.rotation.tolist()
            tx, ty, tz = current.translation.tolist()
            e0, e1, e2, d0, d1 = axis_task_error(
                (r00, r01, r02, r10, r11, r12, r20, r21, r22), px - tx, py - ty, pz - tz, ax, ay, az
            )
            self.last_error = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2 + d1 * d1 + d0 * d0)
            if self.last_error < self.tolerance:
                break
            err[:] = (e0, e1, e2, -d1, d0)
            jac[:] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:5]
            damped_step(jac, err, self._damping_eye5, gram, x, dq)
            q += dq
            if clip:
                np.clip(q, self.lower, self.upper, out=q)
        return q
