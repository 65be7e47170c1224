"""The wrist sensor's pressing force, written once for one world and for many.

The force sensor gives the force the flange exerts on the tool subtree and the accelerometer (at
the tool's centre of mass) its proper acceleration ``a - g``, both in the sensor's frame: the
contact force on the tool is ``m_tool (a - g) - F_sensor``, and the pressing force is minus its
component along the surface normal ``n``, ``n . R (F_sensor - m_tool (a - g))``. MuJoCo's sensor
misses the polishing friction, which its actuators apply through the joints
(:mod:`fuzzy_foaic.plants.friction`); its component along ``n`` is taken off, as the tool would
carry it to a real sensor.

:func:`wrist_readings` is one compiled loop (numba, no fast-math: the IEEE operations in the order
written) over a stack of worlds: a single run's :meth:`Plant.observed_force
<fuzzy_foaic.plants.base.Plant.observed_force>` calls it on a stack of one,
:class:`~fuzzy_foaic.plants.world_group.VectorGroup` on its worlds.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def wrist_readings(sensordata, force_adr, accel_adr, tool_mass, rot9, normal, friction, forces, directions, out):  # pragma: no cover - compiled
    """The pressing force [N] of each world ``w`` of a stack along its unit ``normal[w]`` [world],
    into ``out[w]``: ``n . R (F - m_tool a)`` from the wrist's force reading ``F`` [N] at
    ``sensordata[w, force_adr:+3]`` and the accelerometer's ``a`` [m/s^2] at
    ``sensordata[w, accel_adr:+3]`` (sensor frame, whose rotation to the world is ``rot9[w]``, 9
    entries row by row; ``tool_mass[w]`` [kg] the sensed tool's), less, where ``friction[w]``, the
    friction dampers' share ``sum_a f_a (d_a . n)`` (``forces[w]`` (4,) [N] along the unit
    ``directions[w]`` (4, 3) [world], in ``friction.ACTUATORS`` order)."""
    for w in range(out.shape[0]):
        m = tool_mass[w]
        x = sensordata[w, force_adr] - m * sensordata[w, accel_adr]
        y = sensordata[w, force_adr + 1] - m * sensordata[w, accel_adr + 1]
        z = sensordata[w, force_adr + 2] - m * sensordata[w, accel_adr + 2]
        r = rot9[w]
        nx, ny, nz = normal[w, 0], normal[w, 1], normal[w, 2]
        pressing = (nx * (r[0] * x + r[1] * y + r[2] * z) + ny * (r[3] * x + r[4] * y + r[5] * z)
                    + nz * (r[6] * x + r[7] * y + r[8] * z))  # fmt: skip
        if friction[w]:
            total = 0.0
            for a in range(4):
                d = directions[w, a]
                total = total + forces[w, a] * (d[0] * nx + d[1] * ny + d[2] * nz)
            pressing = pressing - total
        out[w] = pressing
