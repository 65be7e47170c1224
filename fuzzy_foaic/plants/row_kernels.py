"""A world group's period as compiled loops over its rows: the bookkeeping between the simulators' calls.

:class:`~fuzzy_foaic.plants.world_group.VectorGroup` keeps one row per world in arrays
(``(worlds, ...)``); each function here takes the period's ``rows`` (the worlds still running, in
the order of the arrays gathered from the physics provider) and does, world by world in one
compiled loop (numba, no fast-math: every ``+ - * /`` is IEEE's, in the order written), what the
single run does for its one world. The per-world arithmetic is the single run's own function
(:func:`~fuzzy_foaic.plants.wrist.pressing_force`, :func:`~fuzzy_foaic.plants.friction.aim_one`,
:func:`~fuzzy_foaic.plants.ik_step.damped_one`, the joint PD of
:func:`~fuzzy_foaic.plants.inner_loop.pd_acceleration` compiled from its source), so every number
is the single run's bit for bit; what is new here is only the loop over rows, which costs one call
a period whatever the group's size, where array operations would cost one call each.

Arguments named after a :class:`VectorGroup` attribute are that attribute (indexed by row); the
``(len(rows), ...)`` arrays are in ``rows``' order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .friction import aim_one
from .ik_step import damped_one
from .inner_loop import pd_acceleration
from .wrist import pressing_force

_pd = njit(cache=True, nogil=True)(pd_acceleration)
"""The joint PD of one joint on floats: :func:`~fuzzy_foaic.plants.inner_loop.pd_acceleration`'s own source, compiled."""


@njit(cache=True, nogil=True)
def observe_rows(rows, sd, rot, tip, forces, force_adr, accel_adr, tool_mass, normal, friction_on, directions, offset, fn,
                 flat, wrist, f_e, x_n):  # fmt: skip  # pragma: no cover - compiled
    """The wrist's pressing force of each row (into ``wrist[j]``, the feed-forward's force),
    its true normal force ``f_e`` [N] and, on the flat wall (``flat``), the tip's depth ``x_n`` [m]
    along the normal (``n . tip - offset``); ``sd``, ``rot``, ``tip``, ``forces``: the rows' sensor
    data, sensor rotations (9), tip positions [m, world] and friction forces (4) [N]."""
    for k in range(rows.shape[0]):
        j = rows[k]
        nx, ny, nz = normal[j, 0], normal[j, 1], normal[j, 2]
        wrist[j] = pressing_force(sd[k], force_adr, accel_adr, tool_mass[j], rot[k], nx, ny, nz, friction_on[j], forces[k],
                                  directions[j])  # fmt: skip
        f_e[k] = fn[j]
        if flat:
            x_n[k] = tip[k, 0] * nx + tip[k, 1] * ny + tip[k, 2] * nz - offset[j]


@njit(cache=True, nogil=True)
def plane_targets(rows, x_c, py, tip, tip_axis, time_s, surface_x, height, path_log, path_count, target):  # pragma: no cover - compiled
    """The flat wall's IK targets ``(surface_x + x_c, y(t), height)`` [m, world] into ``target``,
    after logging each row's path error first (``(t, e_y^2 + e_z^2, the tool axis' x)`` into
    ``path_log[j, path_count[j]]``, :meth:`ArmPlant._log_path_plane`); ``py``: each row's path ``y`` [m]."""
    for k in range(rows.shape[0]):
        j = rows[k]
        ey, ez = tip[k, 1] - py[k], tip[k, 2] - height[j]
        slot = path_count[j]
        path_log[j, slot, 0] = time_s[j]
        path_log[j, slot, 1] = ey * ey + ez * ez
        path_log[j, slot, 2] = tip_axis[k]
        path_count[j] = slot + 1
        target[k, 0] = surface_x[j] + x_c[k]
        target[k, 1] = py[k]
        target[k, 2] = height[j]


@njit(cache=True, nogil=True)
def ik_rows(rows, pose, jac, target, axis, lambda2, tolerance, q_ik, scratch):  # pragma: no cover - compiled
    """One damped-least-squares step of each row's IK reference ``q_ik[j]`` (in place) towards
    ``target[k]`` with its tool axis ``axis[k]``, from the frame's placement and Jacobian at it
    (``pose``, ``jac``: :meth:`Physics.frame_kinematics`); ``scratch`` (7, 5)."""
    for k in range(rows.shape[0]):
        j = rows[k]
        damped_one(pose[k], jac[k], target[k], axis[k], lambda2[j], tolerance[j], q_ik[j], scratch)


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
    ``max`` over Python floats and ``numpy.fmax`` ignore it), into ``ok``."""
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


@njit(cache=True, nogil=True)
def before_step(rows, fn, friction_on, mu, vel6, friction_normal, directions, solref0, solref_damping, solref, gear, bias,
                force_range, lit):  # fmt: skip  # pragma: no cover - compiled
    """The model values each row holds over its next period: the surface ``solref`` (``solref0[k]``,
    the row's ``solref_damping``) and, with friction on, its dampers aimed and scaled at the tip's
    velocity for the normal force ``fn`` (:func:`~fuzzy_foaic.plants.friction.aim_one`; ``directions[j]``
    keeps the aim) or switched off out of contact. ``lit[k]``: the row's dampers were aimed."""
    aim, damping = np.empty((4, 3)), np.empty(4)
    for k in range(rows.shape[0]):
        j = rows[k]
        solref[j, 0] = solref0[k]
        solref[j, 1] = solref_damping[j]
        lit[k] = friction_on[j] and fn[j] > 0.0
        if lit[k]:
            lim = aim_one(vel6[j, 3], vel6[j, 4], vel6[j, 5], friction_normal[j, 0], friction_normal[j, 1],
                          friction_normal[j, 2], mu[j] * fn[j], aim, damping)  # fmt: skip
            for a in range(4):
                for c in range(3):
                    directions[j, a, c] = aim[a, c]
                    gear[j, a, c] = aim[a, c]
                bias[j, a] = damping[a]
                force_range[j, a, 0] = -lim
                force_range[j, a, 1] = lim
        elif friction_on[j]:
            for a in range(4):
                bias[j, a] = 0.0
                force_range[j, a, 0] = 0.0
                force_range[j, a, 1] = 0.0


@njit(cache=True, nogil=True)
def after_step(rows, contact, velocity, clock, period_s, dt, fn, vel6, time_s, reset_flag):  # pragma: no cover - compiled
    """After the physics: each row's normal force (``contact[k]`` [N]) and tip velocity
    (``velocity[k]`` [m/s, world]) kept for the next period, its clock advanced by the period, and
    a MuJoCo reset noted (``clock[k]``, the physics' time [s], behind the period's end by more
    than half a physics step)."""
    for k in range(rows.shape[0]):
        j = rows[k]
        fn[j] = contact[k]
        vel6[j, 3], vel6[j, 4], vel6[j, 5] = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        time_s[j] = time_s[j] + period_s
        reset_flag[j] = reset_flag[j] or clock[k] < time_s[j] - 0.5 * dt[j]
