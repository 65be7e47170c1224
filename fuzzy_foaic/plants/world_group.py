"""The plants' hot path over many worlds: wrist reading, IK step, computed torque, friction, physics.

A :class:`VectorGroup` holds worlds of one plant class and one joint count whose joint reference
is a closed form (the 1-DOF slider) or one damped-least-squares step towards a point on a flat
wall (the arms on ``surface.shape = "plane"`` without tilt). It performs, for all of them, what
:class:`~fuzzy_foaic.plants.base.Plant`'s ``observed_force``, ``command`` and ``advance`` perform
for one, in the same order and with the same IEEE operations written on arrays (one row per
world); the IK step is the single run's own compiled loop over worlds (:mod:`~fuzzy_foaic.plants.ik_step`),
so every number equals the single run's bit for bit. Everything the group asks of the simulators
goes through its physics provider (:class:`~fuzzy_foaic.plants.provider.Physics`): one
``mujoco.batch.Batch`` and Pinocchio's calls world by world on the CPU
(:class:`~fuzzy_foaic.plants.physics.BatchPhysics`), or MuJoCo Warp on a device
(:class:`~fuzzy_foaic.plants.warp.WarpPhysics`). The writes (``ctrl``, the surface ``solref``, the
friction actuators) and the reads (sensors, sites, joints) are array operations over the group's
worlds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .arm import ArmPlant
from .base import Plant
from .friction import aim_and_scale
from .ik_step import damped_axis_steps
from .inner_loop import feedforward_torques, pd_acceleration
from .onedof import OneDofPlant
from .provider import Physics
from .wrist import wrist_readings


def vector_key(plant: Plant) -> tuple | None:
    """The group a plant's world can join (the 1-DOF; an arm on the flat wall, or on a workpiece,
    whose geometry each world then computes through its plant's own
    :meth:`~fuzzy_foaic.plants.arm.ArmPlant.workpiece_target`), or ``None`` (stepped through its
    plant's methods)."""
    if isinstance(plant, OneDofPlant):
        return (type(plant), plant.model.nv)
    if isinstance(plant, ArmPlant):
        return (type(plant), plant.model.nv, plant.workpiece is not None)
    return None


def group_key(plant: Plant) -> tuple | None:
    """The batch group a plant's world can join: its :func:`vector_key`, its physics substeps and its
    MuJoCo model's structure (:attr:`Plant.structure`: one batch model per group); ``None`` for a
    plant without a batched form."""
    key = vector_key(plant)
    return None if key is None else (*key, plant.substeps, plant.structure)


_ROW_LISTS = (
    "plants", "keep_directions", "surface_of", "stiffness",
)  # fmt: skip
"""A :class:`VectorGroup`'s per-world Python objects (one list entry per world)."""
_ROW_SCALARS = {
    "dt": float, "kp": float, "kd": float, "compensate": bool, "feedforward": bool, "tool_mass": float, "offset": float,
    "friction_on": bool, "mu": float, "time_s": float, "x_c": float, "started": bool, "reset_flag": bool, "fn": float,
    "lambda2": float, "tolerance": float, "surface_x": float, "path_of": np.intp, "height": float,
    "path_count": np.intp, "joint_offset": float, "half_span": float, "solref_scales": float, "solref_damping": float,
    "wrist": float,
}  # fmt: skip
"""A :class:`VectorGroup`'s per-world numbers (one array entry per world)."""


class VectorGroup:
    """Worlds of one :func:`group_key`, stepped as arrays (module docstring).

    Args:
        plants: the worlds' plants, at rest.
        physics: the provider of their physics, built from the same plants
            (:class:`~fuzzy_foaic.plants.physics.BatchPhysics` or :class:`~fuzzy_foaic.plants.warp.WarpPhysics`).
    """

    def __init__(self, plants: Sequence[Plant], physics: Physics) -> None:
        p0 = plants[0]
        self.key = group_key(p0)
        self.arm = isinstance(p0, ArmPlant)
        self.curved = self.arm and p0.workpiece is not None
        """On a workpiece (not the flat wall): the target, the normals and the depth per world."""
        self.nv = nv = p0.model.nv
        self.period_s = p0.period_s
        self.force_adr, self.accel_adr = p0.sensor_addresses
        n = len(plants)
        for name in _ROW_LISTS:
            setattr(self, name, [None] * n)
        for name, dtype in _ROW_SCALARS.items():
            setattr(self, name, np.zeros(n, dtype=dtype))
        for name, width in (("damping", nv), ("normal", 3), ("friction_normal", 3), ("ff_normal", 3), ("q_ref_prev", nv),
                            ("v_ref_prev", nv), ("vel6", 6)):  # fmt: skip
            setattr(self, name, np.zeros((n, width)))
        self.directions = np.zeros((n, 4, 3))
        self._surfaces: dict[tuple, int] = {}
        if self.arm:
            self.q_ik = np.zeros((n, nv))
            self.axis = np.zeros((n, 3))
            self._strokes: dict[tuple, int] = {}
            self.paths: list[tuple] = []
            self.path_log = np.full((n, max(p.scenario.timing.steps for p in plants) + 1, 3), np.nan)
        self.physics = physics
        for j, p in enumerate(plants):
            self.load(j, p)

    def load(self, j: int, p: Plant) -> None:
        """Give row ``j`` to the plant ``p`` at rest (a world of the batch, or its next episode's
        plant): every per-world value and view, the state the single run keeps in its plant."""
        if group_key(p) != self.key or p.period_s != self.period_s:
            raise ValueError(f"VectorGroup: a {type(p).__name__} of another kind cannot join this group")
        if p.sensor_addresses != (self.force_adr, self.accel_adr):
            raise ValueError("VectorGroup: worlds with another sensor layout cannot share a group")
        if self.plants[j] is not None and self.plants[j] is not p:
            self.physics.load(j, p)  # a world's next run (at construction the physics is built from the plants)
        self.plants[j] = p
        self.dt[j] = p.model.opt.timestep
        self.kp[j], self.kd[j] = p.kp, p.kd
        self.damping[j] = p.joint_damping if p.joint_damping is not None else 0.0
        self.compensate[j] = p.joint_damping is not None
        self.feedforward[j] = bool(p.force_feedforward)
        self.ff_normal[j] = p.normal  # the controller's normal of the flat wall's feed-forward (fixed)
        self.tool_mass[j] = p.tool_mass_kg
        self.normal[j] = p.observed_normal  # the observed force's direction
        self.friction_normal[j] = p.friction_normal  # the true normal the friction acts in
        self.offset[j] = p.surface_offset_m
        f = p.tip_friction
        self.friction_on[j] = f is not None
        self.mu[j] = f.coefficient if f is not None else 0.0
        self.directions[j] = f.direction_lane[0] if f is not None else 0.0
        self.time_s[j] = p.time_s
        self.x_c[j] = p.x_c
        self.q_ref_prev[j] = 0.0
        self.v_ref_prev[j] = 0.0
        self.started[j] = False
        self.reset_flag[j] = False
        self.fn[j] = p.contact_force()
        self.vel6[j] = 0.0
        va = p.surface.velocity_adr
        self.vel6[j, 3:] = p.data.sensordata[va : va + 3]  # the tip's velocity at rest (the friction's aim)
        self.half_span[j] = 0.5 * (p.substeps - 1) * p.model.opt.timestep
        self.solref_scales[j] = p.surface.solref_scale
        self.solref_damping[j] = -p.scenario.surface.damping_n_s_per_m * p.surface.solref_scale
        self.keep_directions[j] = f is not None and (  # what the plant's own wrist reading needs
            (bool(p.force_feedforward) and self.curved) or p.scenario.surface.normal_estimate != "nominal"
        )
        surf = p.scenario.surface  # worlds alike in k_e(t) share its value
        law = (surf.stiffness_n_per_m, surf.stiffness_amplitude_n_per_m, surf.stiffness_frequency_rad_s)
        self.surface_of[j] = self._surfaces.setdefault(law, len(self._surfaces))
        self.stiffness[j] = p.scenario.surface.stiffness
        if self.arm:
            ik = p.ik
            self.q_ik[j] = p.ik_reference
            self.lambda2[j] = ik.lambda2
            self.tolerance[j] = ik.tolerance
            self.axis[j] = p.tool_rotation[:, 2]
            self.surface_x[j] = p.surface_x_m
            stroke = (p.scenario.path, p.scenario.timing.contact_stage_s)
            if stroke not in self._strokes:
                self._strokes[stroke] = len(self.paths)
                self.paths.append(stroke)
            self.path_of[j] = self._strokes[stroke]
            self.height[j] = p.scenario.path.height_z_m
            steps = p.scenario.timing.steps + 1
            if steps > self.path_log.shape[1]:
                grown = np.full((len(self.plants), steps, 3), np.nan)
                grown[:, : self.path_log.shape[1]] = self.path_log
                self.path_log = grown
            self.path_log[j] = np.nan
            self.path_count[j] = 0
        else:
            self.joint_offset[j] = p.joint_offset_m

    # ------------------------------------------------------------------ the period

    def observe(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f_e, x, f_raw)`` of ``rows`` (:meth:`PlantBatch.observe`)."""
        listed = rows.tolist()
        sd, rot, tip = self.physics.sensor_state(listed)
        n = self.normal[rows]
        on = self.friction_on[rows]
        count = len(rows)
        forces = np.ascontiguousarray(self.physics.friction_forces(listed)) if on.any() else np.zeros((count, 4))
        pressing = np.empty(count)
        wrist_readings(sd, self.force_adr, self.accel_adr, self.tool_mass[rows], rot, n, on, forces, self.directions[rows],
                       pressing)  # fmt: skip
        if self.curved:  # the depth in the true workpiece along its local normal
            x_n = np.array([self.plants[j].tip_normal_position() for j in listed])
        else:
            x_n = tip[:, 0] * n[:, 0] + tip[:, 1] * n[:, 1] + tip[:, 2] * n[:, 2] - self.offset[rows]
        self.wrist[rows] = pressing  # the feed-forward's force (command, at the same state)
        return self.fn[rows].copy(), x_n, pressing

    def command(self, rows: np.ndarray, x_c: np.ndarray) -> np.ndarray:
        """The inner loop's torques of ``rows`` towards ``x_c`` [m along n]: ``(len(rows), nv)``."""
        self.x_c[rows] = x_c
        listed = rows.tolist()
        qpos, qvel = self.physics.joint_state(listed)
        qr = self._joint_reference(rows, x_c) if self.arm else (x_c - self.joint_offset[rows])[:, None]
        first = ~self.started[rows]
        q1 = np.where(first[:, None], qr, self.q_ref_prev[rows])
        v_ref, a_cmd = pd_acceleration(
            qr, q1, self.v_ref_prev[rows], qpos, qvel, self.kp[rows, None], self.kd[rows, None], self.period_s
        )
        self.q_ref_prev[rows] = qr
        self.v_ref_prev[rows] = v_ref
        self.started[rows] = True
        ff = self.feedforward[rows]
        tau = self.physics.inverse_dynamics(listed, a_cmd)
        comp = self.compensate[rows]
        if comp.any():
            tau = np.where(comp[:, None], tau + self.damping[rows] * qvel, tau)
        if ff.any():
            # J^T n f of the wrist reading observed this period; on a workpiece the normal has just
            # moved (the target's), and the plant reads its force along it from its own data
            k = np.nonzero(ff)[0]
            if self.curved:
                for i in k.tolist():
                    tau[i] += self.plants[listed[i]].contact_feedforward()
            else:
                w = rows[k]
                jac = self.physics.tip_jacobians(w.tolist(), qpos[k])
                tau[k] += feedforward_torques(jac, self.ff_normal[w] * self.wrist[w, None])
        return tau

    def _joint_reference(self, rows: np.ndarray, x_c: np.ndarray) -> np.ndarray:
        """The arms' joint references: one damped-least-squares step (:meth:`DampedLeastSquaresIK._solve_axis`)
        from each world's last reference towards the tip on the wall at ``x_c``, logging the path
        error first (:meth:`ArmPlant._log_path_plane`)."""
        count = len(rows)
        t_now = self.time_s[rows]
        if self.curved:
            targets = [self.plants[j].workpiece_target(float(x), float(t)) for j, x, t in zip(rows.tolist(), x_c.tolist(), t_now.tolist())]
            listed = rows.tolist()
            target = np.array([tg for tg, _ in targets])
            axis = np.array([n for _, n in targets])
            self.normal[rows] = axis
            self.friction_normal[rows] = [self.plants[j].friction_normal for j in listed]
            return self._ik_step(rows, target, axis)
        strokes = self.path_of[rows]
        if len(self.paths) == 1 and t_now.min() == t_now.max():  # one stroke, one clock: one y
            path, stage = self.paths[0]
            py = np.full(count, path.y(float(t_now[0]), stage))
        else:
            py = np.array([self.paths[g][0].y(float(t), self.paths[g][1]) for g, t in zip(strokes.tolist(), t_now.tolist())])
        px = self.surface_x[rows] + x_c
        pz = self.height[rows]
        listed = rows.tolist()
        tip, tip_axis = self.physics.tip_state(listed)
        ey, ez = tip[:, 1] - py, tip[:, 2] - pz
        slot = self.path_count[rows]
        self.path_log[rows, slot] = np.stack([t_now, ey * ey + ez * ez, tip_axis], axis=1)
        self.path_count[rows] = slot + 1
        return self._ik_step(rows, np.stack([px, py, pz], axis=1), self.axis[rows])

    def _ik_step(self, rows: np.ndarray, target: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """One damped-least-squares step of every world of ``rows`` towards the tip at
        ``target`` (len(rows), 3) [m, world] with the tool axis ``axis`` (len(rows), 3)
        (:meth:`DampedLeastSquaresIK._solve_axis`, one iteration, no clipping)."""
        q = self.q_ik[rows]
        pose, jac = self.physics.frame_kinematics(rows.tolist(), q)  # Pinocchio's kinematics per world
        error = np.empty(len(rows))
        damped_axis_steps(pose, jac, target, axis, self.lambda2[rows], self.tolerance[rows], q, error)
        self.q_ik[rows] = q
        return q

    def advance(self, rows: np.ndarray, tau: np.ndarray) -> None:
        """Write ``tau``, aim the friction, set ``k_e`` and run the physics of ``rows`` (one period);
        read what the next period's observation needs (contact force, tip velocity)."""
        fn = self.fn[rows]
        on = self.friction_on[rows] & (fn > 0.0)
        aimed = on.any()
        if aimed:
            gear, damping, limit = self._friction_coefficients(rows, fn)
            ranges = np.stack([-limit, limit], axis=1)[:, None, :].repeat(4, axis=1)  # (n, 4, 2)
            self.directions[rows[on]] = gear[on]
        off = self.friction_on[rows] & ~on
        listed = rows.tolist()
        midpoints = (self.physics.time[listed] + self.half_span[listed]).tolist()  # where ``k_e`` is taken [s]
        solref0 = self._solref0(listed, midpoints)
        friction = (gear, damping, ranges) if aimed else None
        times = self._step_physics(rows, tau, solref0, on, off, friction)
        if aimed:
            for k in np.nonzero(on)[0].tolist():
                j = listed[k]
                if self.keep_directions[j]:
                    self.plants[j].tip_friction.hold(gear[k])
        self.time_s[rows] += self.period_s
        self.reset_flag[rows] |= times < self.time_s[rows] - 0.5 * self.dt[rows]

    def _step_physics(self, rows, tau, solref0, on, off, friction) -> np.ndarray:
        """Write the torques, the surface ``solref`` and the friction's aim (``friction``: gears,
        dampers and ranges where ``on``; zeroed where ``off``), run the worlds' period, read their
        normal force and tip velocity; returns the worlds' physics clocks [s]."""
        ph = self.physics
        ph.solref[rows, 0] = solref0
        ph.solref[rows, 1] = self.solref_damping[rows]
        if friction is not None:
            gear, damping, ranges = friction
            lit = rows[on]
            ph.gear[lit] = gear[on]
            ph.bias[lit] = damping[on]
            ph.range[lit] = ranges[on]
        if off.any():
            dark = rows[off]
            ph.bias[dark] = 0.0
            ph.range[dark] = 0.0
        ph.step(rows, tau)
        self.fn[rows] = ph.contact_force(rows)
        self.vel6[rows, 3:] = ph.tip_velocity(rows)
        return ph.time[rows]

    def _solref0(self, rows: list[int], midpoints: list[float]) -> list[float] | np.ndarray:
        """The surface ``solref[0]`` of each world for its period's midpoint: ``-k_e(t) s``
        (:meth:`CompliantSurface.set`), computed once for the worlds that share surface and time."""
        if len(self._surfaces) == 1 and rows and min(midpoints) == max(midpoints):  # one law, one clock
            return -self.stiffness[rows[0]](midpoints[0]) * self.solref_scales[rows]
        cache: dict[tuple, float] = {}
        out = []
        scales = self.solref_scales[rows].tolist()
        for j, t, scale in zip(rows, midpoints, scales):
            key = (self.surface_of[j], t)
            k_e = cache.get(key)
            if k_e is None:
                k_e = cache[key] = self.stiffness[j](t)
            out.append(-k_e * scale)
        return out

    def _friction_coefficients(self, rows: np.ndarray, fn: np.ndarray):
        """:meth:`TipFriction.update`'s aim and scale (:func:`~fuzzy_foaic.plants.friction.aim_and_scale`)
        for every world of ``rows`` (used where in contact with friction on): the four directions
        (n, 4, 3), dampers (n, 4) and limits (n,)."""
        count = len(rows)
        gear, damping, limit = np.empty((count, 4, 3)), np.empty((count, 4)), np.empty(count)
        aim_and_scale(self.vel6[rows, 3:], self.friction_normal[rows], self.mu[rows] * fn, gear, damping, limit)
        return gear, damping, limit

    def finish(self, j: int) -> None:
        """Give world ``j``'s plant the path log the single run would have kept (for its path metrics)."""
        if self.arm and not self.curved:  # a workpiece's plant kept its own log
            c = int(self.path_count[j])
            self.plants[j].keep_path_log([tuple(row) for row in self.path_log[j, :c].tolist()])
