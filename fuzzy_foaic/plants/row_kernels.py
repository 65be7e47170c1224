"""A world group's bookkeeping around the physics as compiled loops over its rows.

:class:`~fuzzy_foaic.plants.world_group.VectorGroup` keeps one row per world in arrays
(``(worlds, ...)``); its period is a few compiled loops over the period's ``rows`` (the worlds
still running, in the order of the arrays gathered from the physics provider), each doing world by
world (numba, no fast-math: every ``+ - * /`` is IEEE's, in the order written) what the single
run does for its one world, one call a period whatever the group's size. The loops that call a
world's compiled arithmetic live beside it, so that numba's cache (renewed when a function's own
file changes) never keeps an old copy of it: :func:`~fuzzy_foaic.plants.wrist.observe_rows`,
:func:`~fuzzy_foaic.plants.ik_step.ik_rows`, :func:`~fuzzy_foaic.plants.inner_loop.pd_rows`,
:func:`~fuzzy_foaic.plants.inner_loop.add_damping`, :func:`~fuzzy_foaic.plants.inner_loop.torques_ok`,
:func:`~fuzzy_foaic.plants.friction.aim_rows`. Here are the others: the flat wall's targets and
path log, the surface's ``solref``, and what the physics leaves for the next period.

Arguments named after a :class:`VectorGroup` attribute are that attribute (indexed by row); the
``(len(rows), ...)`` arrays are in ``rows``' order.
"""

from __future__ import annotations

from numba import njit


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


@njit(cache=True, nogil=True)
def set_solref(rows, solref0, solref_damping, solref):  # pragma: no cover - compiled
    """Each row's surface ``solref`` for its next period: ``(solref0[k], solref_damping[j])``
    (``-k_e s``, ``-d_e s``: :meth:`~fuzzy_foaic.plants.surface.CompliantSurface.set`)."""
    for k in range(rows.shape[0]):
        j = rows[k]
        solref[j, 0] = solref0[k]
        solref[j, 1] = solref_damping[j]
