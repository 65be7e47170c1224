"""The wrist sensor's pressing force, written once for one world and for many.

The force sensor gives the force the flange exerts on the tool subtree and the accelerometer (at
the tool's centre of mass) its proper acceleration ``a - g``, both in the sensor's frame: the
contact force on the tool is ``m_tool (a - g) - F_sensor``, and the pressing force is minus its
component along the surface normal ``n``, ``n . R (F_sensor - m_tool (a - g))``. MuJoCo's sensor
misses the polishing friction, which its actuators apply through the joints
(:mod:`fuzzy_foaic.plants.friction`); its component along ``n`` is taken off, as the tool would
carry it to a real sensor.

Each function works element by element: on one world's floats (:meth:`Plant.observed_force
<fuzzy_foaic.plants.base.Plant.observed_force>`, a few floats are cheaper than numpy calls) or on
arrays of worlds (:class:`~fuzzy_foaic.plants.world_group.VectorGroup`), the same IEEE operations
in the same order.
"""

from __future__ import annotations


def along(n, rot9, x, y, z):
    """``n . (R v)``: the rotated vector ``v = (x, y, z)`` along ``n = (nx, ny, nz)``, ``R`` a
    row-major 3 x 3 given as its 9 entries (``rot9[i]``)."""
    nx, ny, nz = n
    r = rot9
    return nx * (r[0] * x + r[1] * y + r[2] * z) + ny * (r[3] * x + r[4] * y + r[5] * z) + nz * (r[6] * x + r[7] * y + r[8] * z)


def pressing_force(force, accel, tool_mass, rot9, n):
    """The pressing force [N] along the unit ``n`` [world] from the wrist's force reading ``force``
    ``(fx, fy, fz)`` [N] and the accelerometer's ``accel`` [m/s^2], both in the sensor frame whose
    rotation to the world is ``rot9``; ``tool_mass`` [kg] the sensed tool's."""
    fx, fy, fz = force
    ax, ay, az = accel
    m = tool_mass
    return along(n, rot9, fx - m * ax, fy - m * ay, fz - m * az)


def friction_along(forces, directions, n):
    """``sum_a f_a (d_a . n)`` [N]: the friction dampers' forces ``forces`` (one per damper, in
    ``friction.ACTUATORS`` order) along their unit ``directions`` ``((dx, dy, dz), ...)``, seen along ``n``."""
    nx, ny, nz = n
    total = 0.0
    for f, (dx, dy, dz) in zip(forces, directions):
        total = total + f * (dx * nx + dy * ny + dz * nz)
    return total
