"""The inner loop's arithmetic, written once for one world and for many: the joint PD's reference
velocity and commanded acceleration (:func:`pd_acceleration`) and the force feed-forward's
``J^T f`` (:func:`feedforward_torques`). A plant's own :meth:`~fuzzy_foaic.plants.base.Plant.command`
(one world) and :class:`~fuzzy_foaic.plants.world_group.VectorGroup` (worlds as lanes) both call
them, so a world's torque is the same numbers alone and in a batch by construction.

The computed torque itself is Pinocchio's ``rnea`` on the controller's model
(:mod:`.controller_models` for many worlds)."""

from __future__ import annotations

import numpy as np


def pd_acceleration(q_ref, q_ref_prev, v_ref_prev, q, v, kp, kd, period_s):
    """The joint PD around the reference's own motion: ``v_ref = (q_ref - q_ref_prev) / T`` and
    ``a_cmd = (v_ref - v_ref_prev) / T + k_d (v_ref - v) + k_p (q_ref - q)`` [rad/s, rad/s^2 or m/s,
    m/s^2], the reference's velocity and acceleration by backward differences over the period
    ``T = period_s`` [s]. Element by element: on one joint's floats (a plant's few joints are cheaper
    that way than as numpy calls) or on arrays of joints and worlds, the same operations in the same
    order. Returns ``(v_ref, a_cmd)``."""
    v_ref = (q_ref - q_ref_prev) / period_s
    return v_ref, (v_ref - v_ref_prev) / period_s + kd * (v_ref - v) + kp * (q_ref - q)


def feedforward_torques(jac: np.ndarray, force_world: np.ndarray) -> np.ndarray:
    """``J^T f`` (n, nv) [N m or N]: the joint torques that balance the forces ``force_world`` (n, 3)
    [N, world] at tips whose translational Jacobians are ``jac`` (n, 3, nv) [world]. One stacked
    product: each world's numbers are those of its own ``jac.T @ f`` (the same matrix-vector kernel)."""
    return np.matmul(jac.transpose(0, 2, 1), force_world[:, :, None])[:, :, 0]
