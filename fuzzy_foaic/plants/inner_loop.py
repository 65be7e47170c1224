"""The inner loop's arithmetic, written once for one world and for many: the joint PD's reference
velocity and commanded acceleration (:func:`pd_acceleration`) and the force feed-forward's
``J^T f`` (:func:`feedforward_torques`). A plant's own :meth:`~fuzzy_foaic.plants.base.Plant.command`
(one world) and :class:`~fuzzy_foaic.plants.world_group.VectorGroup` (worlds as lanes) both call
them, so a world's torque is the same numbers alone and in a batch by construction; the batch's
compiled loops over its rows (:func:`pd_rows`, :func:`add_damping`, :func:`torques_ok`, the test
of :meth:`Plant.command_is_finite <fuzzy_foaic.plants.base.Plant.command_is_finite>`) are here.

The computed torque itself is Pinocchio's ``rnea`` on the controller's model
(:mod:`.controller_models` for many worlds)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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


_pd = njit(cache=True, nogil=True)(pd_acceleration)
"""The joint PD of one joint on floats: :func:`pd_acceleration`'s own source, compiled (for :func:`pd_rows`)."""


@njit(cache=True, nogil=True)
def pd_rows(rows, qr, qpos, qvel, q_ref_prev, v_ref_prev, started, kp, kd, period_s, a_cmd):  # pragma: no cover - compiled
    """The joint PD of each row towards its reference ``qr[k]`` (the previous reference its own at
    the first period) into ``a_cmd[k]`` [rad/s^2 or m/s^2]; keeps ``qr`` and the reference velocity
    for the next period."""
    nv = qr.shape[1]
    for k in range(rows.shape[0]):
        j = rows[k]
        first = not started[j]
        for i in range(nv):
            q1 = qr[k, i] if first else q_ref_prev[j, i]
            v_ref, a = _pd(qr[k, i], q1, v_ref_prev[j, i], qpos[k, i], qvel[k, i], kp[j], kd[j], period_s)
            q_ref_prev[j, i] = qr[k, i]
            v_ref_prev[j, i] = v_ref
            a_cmd[k, i] = a
        started[j] = True


@njit(cache=True, nogil=True)
def add_damping(rows, tau, qvel, damping, compensate):  # pragma: no cover - compiled
    """``tau += D v`` (in place) where the controller compensates the joints' damping ``D``."""
    for k in range(rows.shape[0]):
        j = rows[k]
        if compensate[j]:
            for i in range(tau.shape[1]):
                tau[k, i] = tau[k, i] + damping[j, i] * qvel[k, i]


@njit(cache=True, nogil=True)
def torques_ok(tau, limit, ok):  # pragma: no cover - compiled
    """Each row's torque is finite and below ``limit`` (MuJoCo's ``mjMAXVAL``): the first joint's
    not NaN and the largest magnitude of the others below it (a NaN after the first ignored, as
    ``max`` over Python floats and ``numpy.fmax`` ignore it), into ``ok``. Returns how many are."""
    count = 0
    for k in range(tau.shape[0]):
        top = abs(tau[k, 0])
        if math.isnan(top):
            ok[k] = False
            continue
        for i in range(1, tau.shape[1]):
            v = abs(tau[k, i])
            if v > top:
                top = v
        ok[k] = top < limit
        count += ok[k]
    return count
