"""Polishing friction at the tool tip, integrated by MuJoCo: two force-limited tangential dampers.

The surface contact is frictionless (its very soft impedance is the price of
the N/m stiffness, :mod:`fuzzy_foaic.plants.surface`), so the Coulomb friction
of the polishing contact is modelled apart, as a regularised Coulomb law

    F_t = -clip(c v_t, mu f_n),   c = mu f_n / v_eps,

(``v_t`` the tip's velocity in the true tangent plane [m/s], ``f_n`` the normal
contact force [N], ``v_eps`` = :data:`SMOOTHING_M_S`): a stiff damper below
``v_eps`` (stick), the Coulomb force ``mu f_n`` above it (slip). Two MuJoCo
actuators act at the tip site along the tangent directions ``t_1`` (the sliding
direction) and ``t_2`` (across it), each a velocity damper (``biasprm``) whose
force is limited to ``[-mu f_n, mu f_n]`` (``forcerange``). MuJoCo computes it
every physics step and the ``implicitfast`` integrator takes the damping
implicitly (a clamped actuator contributes no damping derivative), so the stiff
stick damper is stable at any step; the plant re-aims and re-scales the
actuators once per control period (:meth:`TipFriction.update`) from the normal
force and the tip's velocity at the period's start (a contact made or lost inside
a period switches the friction at the next one).

Across the sliding direction the damping is ``mu f_n / sqrt(|v_t|^2 + v_eps^2)``,
the slope of the isotropic law there (a small sideways velocity turns the
friction force rather than adding to it). Each limit bounds its own axis, so the
combined force can exceed ``mu f_n`` (up to ``sqrt(2) mu f_n``) in a period where
the tip starts to slide across the direction it was aimed at: at a stroke's start
the stick holds the arm's sideways (gravity) load along ``t_1`` and the tip then
slides along ``t_2``; the same at a reversal, where the tip passes through rest.
In the 24 arm scenarios with IO-AIC and Fuzzy-FO-AIC, 113 of 51 002 periods in
contact (0.2 %) exceed ``mu f_n`` by more than 1 %, the first period of each
stroke by ``sqrt(2)``. The former friction, re-evaluated every physics step, had
none of this (``docs/open-points.md``, 19).

MuJoCo applies an actuator's force through the joints (``J^T F`` at the tip site):
the motion is that of the force ``F`` acting on the tool at the tip, but MuJoCo's
wrist force sensor, which reports the force transmitted from the flange to the
tool, does not contain it. The plant adds it back (:meth:`TipFriction.force_world`,
``Plant.wrist_force_world``): the reading of a real wrist sensor, which the
friction reaches through the tool.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

SMOOTHING_M_S = 1e-3
"""``v_eps`` [m/s]: below this tangential speed the friction is a damper (stick)."""
REFERENCE_SITE = "tip_friction_frame"
"""World-fixed site whose frame (the world's) holds the actuators' directions."""
ACTUATORS = ("tip_friction_slide", "tip_friction_across")
_SITE = mujoco.mjtObj.mjOBJ_SITE


def add_tip_friction(spec: mujoco.MjSpec, tip_site: str) -> None:
    """Add the two friction actuators (appended after the arm's motors) acting at ``tip_site``."""
    spec.worldbody.add_site(name=REFERENCE_SITE, pos=[0.0, 0.0, 0.0], group=5)
    for name, direction in zip(ACTUATORS, ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])):
        act = spec.add_actuator(
            name=name,
            target=tip_site,
            trntype=mujoco.mjtTrn.mjTRN_SITE,
            refsite=REFERENCE_SITE,
            gear=[*direction, 0.0, 0.0, 0.0],
        )
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = 0.0  # no control input: the force is the damper's alone
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.forcelimited = 1
        act.forcerange = [-1.0, 1.0]


class TipFriction:
    """The friction actuators of a compiled model, re-aimed and re-scaled once per control period.

    Args:
        model: the compiled model (built with :func:`add_tip_friction`); edited in place.
        data: its data.
        tip_site: the site the actuators act at.
        coefficient: Coulomb coefficient ``mu`` (dimensionless).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, tip_site: str, coefficient: float) -> None:
        ids = [model.actuator(name).id for name in ACTUATORS]
        if ids != [model.nu - 2, model.nu - 1]:
            raise ValueError(f"actuators {ACTUATORS}: expected the model's last two")
        first = ids[0]
        self.model, self.data = model, data
        self.coefficient = float(coefficient)
        self._site = model.site(tip_site).id
        self._first = first
        rows = slice(first, first + 2)
        self._gear = model.actuator_gear[rows, :3]  # views into the model: written each period
        self._damping = model.actuator_biasprm[rows, 2]
        self._range = model.actuator_forcerange[rows]
        self._vel6 = np.zeros(6)
        self._directions = tuple(tuple(row) for row in self._gear.tolist())  # t_1, t_2 (mirrored in the gear)
        self.off()

    def off(self) -> None:
        """No friction (no contact)."""
        self._damping[:] = 0.0
        self._range[:] = 0.0
        self._on = False

    def update(self, normal_force_n: float, normal: tuple[float, float, float]) -> None:
        """Aim the actuators in the tangent plane of ``normal`` (unit, world) at the tip's current
        sliding direction and scale them for the normal force ``normal_force_n`` [N]."""
        if normal_force_n <= 0.0:
            if self._on:
                self.off()
            return
        mujoco.mj_objectVelocity(self.model, self.data, _SITE, self._site, self._vel6, 0)
        _, _, _, vx, vy, vz = self._vel6.tolist()
        nx, ny, nz = normal
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        speed = math.sqrt(tx * tx + ty * ty + tz * tz)
        if speed > 1e-9:
            tx, ty, tz = tx / speed, ty / speed, tz / speed
        else:  # at rest: any tangent (the two dampers are then equal)
            tx, ty, tz = _any_tangent(nx, ny, nz)
        limit = self.coefficient * normal_force_n
        self._directions = ((tx, ty, tz), (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx))
        self._gear[:] = self._directions
        self._damping[:] = (-limit / SMOOTHING_M_S, -limit / math.sqrt(speed * speed + SMOOTHING_M_S**2))
        self._range[:] = ((-limit, limit), (-limit, limit))
        self._on = True

    @property
    def sliding_direction(self) -> np.ndarray:
        """``t_1`` (3,), unit, world frame: the tip's tangential velocity direction at the period's start."""
        return np.array(self._directions[0])

    def force_world(self) -> np.ndarray:
        """The friction force (3,) [N] on the tool at the tip, world frame, of the last physics step."""
        f1, f2 = self.data.actuator_force[self._first : self._first + 2].tolist()
        return f1 * np.array(self._directions[0]) + f2 * np.array(self._directions[1])

    def force_along(self, direction: tuple[float, float, float]) -> float:
        """``direction . F`` [N]: :meth:`force_world` along a (unit) world direction, in plain floats."""
        f1, f2 = self.data.actuator_force[self._first : self._first + 2].tolist()
        (ax, ay, az), (bx, by, bz) = self._directions
        x, y, z = direction
        return f1 * (ax * x + ay * y + az * z) + f2 * (bx * x + by * y + bz * z)


def _any_tangent(nx: float, ny: float, nz: float) -> tuple[float, float, float]:
    """A unit vector orthogonal to the unit ``n``."""
    if abs(nx) < 0.9:  # n x e_x
        tx, ty, tz = 0.0, nz, -ny
    else:  # n x e_y
        tx, ty, tz = -nz, 0.0, nx
    s = math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx / s, ty / s, tz / s
