"""Polishing friction at the tool tip, integrated by MuJoCo: four force-limited tangential dampers.

The surface contact is frictionless (its very soft impedance is the price of
the N/m stiffness, :mod:`fuzzy_foaic.plants.surface`), so the Coulomb friction
of the polishing contact is modelled apart, as a regularised Coulomb law

    F_t = -mu f_n v_t / |v_t|  in slip (|v_t| >= v_eps),   F_t = -c v_t,  c = mu f_n / v_eps  in stick,

(``v_t`` the tip's velocity in the true tangent plane [m/s], ``f_n`` the normal
contact force [N], ``v_eps`` = :data:`SMOOTHING_M_S`): a stiff damper below
``v_eps``, the Coulomb force ``mu f_n`` against the sliding above it.

It is built from MuJoCo actuators at the tip site, each a velocity damper
(``biasprm``) whose force is limited to ``[-L, L]`` (``forcerange``), so that
MuJoCo computes them every physics step and the ``implicitfast`` integrator takes
the damping implicitly (a clamped actuator contributes no damping derivative): the
stiff stick damper is stable at any step. The plant aims and scales them once per
control period (:meth:`TipFriction.update`) from the normal force and the tip's
velocity at the period's start (a contact made or lost inside a period switches
the friction at the next one). One limited damper per axis cannot make a disc:
two orthogonal ones allow ``sqrt(2) mu f_n`` when the tip slides across the
direction they were aimed at within a period. Four are used, along ``t_1`` (the
sliding direction at the period's start), ``t_2 = n x t_1`` and the diagonals
``(t_2 +- t_1) / sqrt 2``, each limited to ``L = mu f_n / (1 + sqrt 2)``:

* the forces they can make together are a regular octagon whose inscribed circle
  is the Coulomb circle ``mu f_n``: the friction never exceeds
  ``mu f_n / cos(pi / 8) = 1.082 mu f_n`` in any direction, and in slip along
  ``t_1`` it is exactly ``mu f_n`` (``L (1 + 2 cos(pi / 4))``);
* damping ``L / v_eps`` along ``t_1`` and ``sqrt(2) L / v_eps`` on each diagonal
  saturate together at ``|v| = v_eps`` along ``t_1``: below it the law is the
  damper ``c`` (the diagonals' sum is isotropic, ``sqrt(2) L / v_eps I``);
* across (``t_2``) the damping is ``mu f_n / sqrt(|v_t|^2 + ((1 + sqrt 2) v_eps)^2)``
  (``|v_t|`` the speed it was aimed at): ``L / v_eps`` when aimed at rest, so the
  stick damper is the isotropic ``c`` (``0.9986 c`` across when aimed at
  ``0.2 v_eps``), and ``mu f_n / |v_t|`` in slip well above
  ``(1 + sqrt 2) v_eps`` (2.4 mm/s), the slope of the isotropic law there (a small
  sideways velocity turns the friction rather than adding to it).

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
from numba import njit

SMOOTHING_M_S = 1e-3
"""``v_eps`` [m/s]: below this tangential speed the friction is a damper (stick)."""
REFERENCE_SITE = "tip_friction_frame"
"""World-fixed site whose frame (the world's) holds the actuators' directions."""
ACTUATORS = (
    "tip_friction_slide",
    "tip_friction_diagonal",
    "tip_friction_across",
    "tip_friction_antidiagonal",
)
"""The dampers along ``t_1``, ``(t_1 + t_2) / sqrt 2``, ``t_2``, ``(t_2 - t_1) / sqrt 2``
(the model's last actuators, in this order)."""
SHARE = 1.0 / (1.0 + math.sqrt(2.0))
"""Each damper's limit ``L`` over ``mu f_n``: the octagon's inscribed circle is the Coulomb circle."""
OCTAGON_BOUND = 1.0 / math.cos(math.pi / 8.0)
"""The largest friction force [in units of ``mu f_n``] the dampers can make together, in any direction."""
_R = math.sqrt(0.5)
_SQRT2 = math.sqrt(2.0)
_ACROSS_EPS2 = (SMOOTHING_M_S / SHARE) ** 2


def add_tip_friction(spec: mujoco.MjSpec, tip_site: str) -> None:
    """Add the friction actuators (:data:`ACTUATORS`, appended after the arm's motors) acting at ``tip_site``."""
    spec.worldbody.add_site(name=REFERENCE_SITE, pos=[0.0, 0.0, 0.0], group=5)
    for name in ACTUATORS:
        act = spec.add_actuator(
            name=name,
            target=tip_site,
            trntype=mujoco.mjtTrn.mjTRN_SITE,
            refsite=REFERENCE_SITE,
            gear=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0],  # aimed by TipFriction.update before it acts
        )
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = 0.0  # no control input: the force is the damper's alone
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.forcelimited = 1
        act.forcerange = [-1.0, 1.0]


@njit(cache=True, nogil=True)
def damper_directions(t1, t2):  # pragma: no cover - compiled
    """The four dampers' unit directions in :data:`ACTUATORS` order: ``t_1``, ``(t_1 + t_2) / sqrt 2``,
    ``t_2``, ``(t_2 - t_1) / sqrt 2`` for the orthonormal tangents ``t1``, ``t2`` ``(x, y, z)`` [world]."""
    (ax, ay, az), (bx, by, bz) = t1, t2
    r = _R
    return (
        (ax, ay, az),
        (r * (ax + bx), r * (ay + by), r * (az + bz)),
        (bx, by, bz),
        (r * (bx - ax), r * (by - ay), r * (bz - az)),
    )


@njit(cache=True, nogil=True)
def aim_one(vx, vy, vz, nx, ny, nz, mu_fn, gear, damping):  # pragma: no cover - compiled
    """The four dampers' aim and scale (module docstring) of one world, its tip sliding at
    ``(vx, vy, vz)`` [m/s, world] on a surface of unit normal ``(nx, ny, nz)`` [world] under a
    Coulomb force ``mu_fn = mu f_n`` [N]. Writes ``gear`` (4, 3): the four unit directions [world]
    in :data:`ACTUATORS` order (``t_1`` the tangential velocity's direction, any tangent at rest);
    ``damping`` (4,): their dampers' coefficients [N s/m, negative: ``biasprm[2]``]. Returns their
    force limit ``L`` [N]."""
    eps = SMOOTHING_M_S
    vn = vx * nx + vy * ny + vz * nz
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    speed = math.sqrt(tx * tx + ty * ty + tz * tz)
    if abs(nx) < 0.9:  # at rest: any tangent (the stick damper is isotropic): n x e_x, else n x e_y
        ax, ay, az = 0.0, nz, -ny
    else:
        ax, ay, az = -nz, 0.0, nx
    if speed > 1e-9:
        tx, ty, tz = tx / speed, ty / speed, tz / speed
    else:
        s = math.sqrt(ax * ax + ay * ay + az * az)
        tx, ty, tz = ax / s, ay / s, az / s
    directions = damper_directions((tx, ty, tz), (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx))
    for k in range(4):
        gear[k, 0], gear[k, 1], gear[k, 2] = directions[k]
    lim = SHARE * mu_fn
    along, diagonal = -lim / eps, -_SQRT2 * lim / eps
    damping[0], damping[1] = along, diagonal
    damping[2], damping[3] = -mu_fn / math.sqrt(speed * speed + _ACROSS_EPS2), diagonal
    return lim


@njit(cache=True, nogil=True)
def aim_and_scale(velocity, normal, mu_fn, gear, damping, limit):  # pragma: no cover - compiled
    """:func:`aim_one` of each world ``w`` of a stack (a single run's a stack of one): its tip's
    ``velocity[w]`` (3,) [m/s, world], ``normal[w]``, ``mu_fn[w]``, into ``gear[w]`` (4, 3),
    ``damping[w]`` (4,) and ``limit[w]`` [N]. One compiled loop (no fast-math: IEEE operations in
    the order written)."""
    for w in range(mu_fn.shape[0]):
        limit[w] = aim_one(velocity[w, 0], velocity[w, 1], velocity[w, 2], normal[w, 0], normal[w, 1], normal[w, 2],
                           mu_fn[w], gear[w], damping[w])  # fmt: skip


@njit(cache=True, nogil=True)
def aim_rows(rows, fn, friction_on, mu, vel6, friction_normal, directions, gear, bias, force_range, lit):  # pragma: no cover - compiled
    """The friction of each row of a batch group over its next period: with friction on, its dampers
    aimed and scaled at the tip's velocity (``vel6[j, 3:]`` [m/s, world]) for the normal force
    ``fn[j]`` [N] (:func:`aim_one`; ``directions[j]`` keeps the aim, ``gear``, ``bias``,
    ``force_range`` the model's rows), or switched off out of contact. ``lit[k]``: the row's
    dampers were aimed."""
    aim, damping = np.empty((4, 3)), np.empty(4)
    for k in range(rows.shape[0]):
        j = rows[k]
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


class TipFriction:
    """The friction actuators of a compiled model, re-aimed and re-scaled once per control period.

    Args:
        model: the compiled model (built with :func:`add_tip_friction`); edited in place.
        data: its data.
        tip_site: the site the actuators act at.
        coefficient: Coulomb coefficient ``mu`` (dimensionless).
        velocity_adr: where the tip's linear velocity (3,) [m/s, world frame] is in ``data.sensordata``
            (the velocity sensor of :func:`~fuzzy_foaic.plants.surface.add_contact_sensors`).
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, tip_site: str, coefficient: float, velocity_adr: int
    ) -> None:
        n = len(ACTUATORS)
        ids = [model.actuator(name).id for name in ACTUATORS]
        if ids != list(range(model.nu - n, model.nu)):
            raise ValueError(f"actuators {ACTUATORS}: expected the model's last {n}, in this order")
        first = ids[0]
        self.model, self.data = model, data
        self.coefficient = float(coefficient)
        model.site(tip_site)  # the site the actuators act at must exist (a KeyError naming it otherwise)
        self._rows = slice(first, first + n)
        self._gear = model.actuator_gear[self._rows, :3]  # views into the model: written each period
        self._damping = model.actuator_biasprm[self._rows, 2]
        self._range = model.actuator_forcerange[self._rows]
        self.velocity_adr = velocity_adr
        self._direction_lane = np.zeros((1, 4, 3))
        """The last aim: the four dampers' unit directions [world], a stack of one world (1, 4, 3)."""
        # aim_and_scale's other arguments, a stack of one world: velocity, normal, mu f_n, dampers, limit
        self._lanes = (np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros((1, 4)), np.zeros(1))
        self._force_lane = data.actuator_force[self._rows][None]  # a view: MuJoCo writes it in place
        self._aim(damper_directions((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
        self.off()

    def off(self) -> None:
        """No friction (no contact)."""
        self._damping[:] = 0.0
        self._range[:] = 0.0
        self._on = False

    def _aim(self, directions) -> None:
        """Point the four dampers along ``directions`` (4, 3) (:func:`damper_directions`)."""
        self._direction_lane[0] = directions
        self._gear[:] = self._direction_lane[0]

    def update(self, normal_force_n: float, normal: tuple[float, float, float]) -> None:
        """Aim the actuators in the tangent plane of ``normal`` (unit, world) at the tip's current
        sliding direction and scale them for the normal force ``normal_force_n`` [N]."""
        if normal_force_n <= 0.0:
            if self._on:
                self.off()
            return
        a, (velocity, normal_, mu_fn, damping, limit) = self.velocity_adr, self._lanes
        velocity[0] = self.data.sensordata[a : a + 3]
        normal_[0] = normal
        mu_fn[0] = self.coefficient * normal_force_n
        aim_and_scale(velocity, normal_, mu_fn, self._direction_lane, damping, limit)
        self._gear[:] = self._direction_lane[0]
        self._damping[:] = damping[0]  # in ACTUATORS order
        self._range[:, 0] = -limit[0]
        self._range[:, 1] = limit[0]
        self._on = True

    @property
    def rows(self) -> slice:
        """The friction actuators' rows in the model's actuator arrays (the last four)."""
        return self._rows

    def hold(self, directions) -> None:
        """Take ``directions`` (4, 3) as the last aim, the dampers having been aimed elsewhere (the
        batched engine writes their gears into its own model): :meth:`force_world` then reads this
        data's actuator forces along them."""
        self._direction_lane[0] = directions

    @property
    def sliding_direction(self) -> np.ndarray:
        """``t_1`` (3,), unit, world frame: the tip's tangential velocity direction at the period's start."""
        return self._direction_lane[0, 0].copy()

    def force_world(self) -> np.ndarray:
        """The friction force (3,) [N] on the tool at the tip, world frame, of the last physics step."""
        return self.data.actuator_force[self._rows] @ self._direction_lane[0]

    @property
    def direction_lane(self) -> np.ndarray:
        """The four dampers' unit directions of the last aim (:data:`ACTUATORS` order) as a stack of one
        world (1, 4, 3) [world], the live array (the wrist reading's argument,
        :func:`~fuzzy_foaic.plants.wrist.wrist_readings`)."""
        return self._direction_lane

    @property
    def force_lane(self) -> np.ndarray:
        """The dampers' forces of the last physics step (1, 4) [N], :data:`ACTUATORS` order: a live
        view of the data's ``actuator_force``."""
        return self._force_lane
