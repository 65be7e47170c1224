"""The wrist sensor's pressing force, written once for one world and for many.

The force sensor gives the force the flange exerts on the tool subtree and the accelerometer (at
the tool's centre of mass) its proper acceleration ``a - g``, both in the sensor's frame: the
contact force on the tool is ``m_tool (a - g) - F_sensor``, and the pressing force is minus its
component along the surface normal ``n``, ``n . R (F_sensor - m_tool (a - g))``. MuJoCo's sensor
misses the polishing friction, which its actuators apply through the joints
(:mod:`fuzzy_foaic.plants.friction`); its component along ``n`` is taken off, as the tool would
carry it to a real sensor.

:func:`pressing_force` is one world's reading, compiled (numba, no fast-math: the IEEE operations in
the order written); :func:`wrist_readings` loops it over a stack of worlds (a single run's
:meth:`Plant.observed_force <fuzzy_foaic.plants.base.Plant.observed_force>` calls it on a stack of
one) and :func:`observe_rows` over a batch group's rows (the batch's compiled loops that call a
compiled function live in its module: numba's cache of a function is renewed when its own file
changes, not when another file does).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def pressing_force(reading, force_adr, accel_adr, m, r, nx, ny, nz, friction, forces, directions):  # pragma: no cover - compiled
    """One world's pressing force [N] along the unit normal ``(nx, ny, nz)`` [world]:
    ``n . R (F - m a)`` from the wrist's force reading ``F`` [N] at ``reading[force_adr:+3]`` and
    the accelerometer's ``a`` [m/s^2] at ``reading[accel_adr:+3]`` (sensor frame, whose rotation
    to the world is ``r``, 9 entries row by row; ``m`` [kg] the sensed tool's), less, where
    ``friction``, the friction dampers' share ``sum_a f_a (d_a . n)`` (``forces`` (4,) [N] along the
    unit ``directions`` (4, 3) [world], in ``friction.ACTUATORS`` order)."""
    x = reading[force_adr] - m * reading[accel_adr]
    y = reading[force_adr + 1] - m * reading[accel_adr + 1]
    z = reading[force_adr + 2] - m * reading[accel_adr + 2]
    pressing = (nx * (r[0] * x + r[1] * y + r[2] * z) + ny * (r[3] * x + r[4] * y + r[5] * z)
                + nz * (r[6] * x + r[7] * y + r[8] * z))  # fmt: skip
    if friction:
        total = 0.0
        for a in range(4):
            d = directions[a]
            total = total + forces[a] * (d[0] * nx + d[1] * ny + d[2] * nz)
        pressing = pressing - total
    return pressing


@njit(cache=True, nogil=True)
def wrist_readings(sensordata, force_adr, accel_adr, tool_mass, rot9, normal, friction, forces, directions, out):  # pragma: no cover - compiled
    """:func:`pressing_force` of each world ``w`` of a stack into ``out[w]``: its reading
    ``sensordata[w]``, tool mass ``tool_mass[w]``, sensor rotation ``rot9[w]``, ``normal[w]``,
    ``friction[w]``, ``forces[w]``, ``directions[w]``."""
    for w in range(out.shape[0]):
        out[w] = pressing_force(sensordata[w], force_adr, accel_adr, tool_mass[w], rot9[w], normal[w, 0], normal[w, 1],
                                normal[w, 2], friction[w], forces[w], directions[w])  # fmt: skip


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
