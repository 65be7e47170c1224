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
from .friction import aim_rows
from .ik_step import ik_rows
from .inner_loop import add_damping, feedforward_torques, pd_rows
from .onedof import OneDofPlant
from .provider import Physics, row_selector
from .row_kernels import after_step, plane_targets, set_solref
from .wrist import observe_rows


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
        self._scratch = np.empty((7, 5))
        """The IK step's working memory (:func:`~fuzzy_foaic.plants.ik_step.ik_rows`)."""
        if self.arm:
            self.q_ik = np.zeros((n, nv))
            self.axis = np.zeros((n, 3))
            self._strokes: dict[tuple, int] = {}
            self.paths: list[tuple] = []
            self.path_log = np.full((n, max(p.scenario.timing.steps for p in plants) + 1, 3), np.nan)
        self.physics = physics
        for j, p in enumerate(plants):
            self.load(j, p)

    @property
    def _any(self) -> tuple[bool, bool, bool]:
        """Whether some world of the group has the friction model, the force feed-forward, a plant
        that keeps the friction's aim (what the period then asks for)."""
        return bool(self.friction_on.any()), bool(self.feedforward.any()), any(self.keep_directions)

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
        rest = p.rest  # (its model and data may be its scene's shared ones, since overwritten)
        self.dt[j] = rest.fields["opt.timestep"]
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
        self.fn[j] = rest.contact_force_n
        self.vel6[j] = 0.0
        self.vel6[j, 3:] = rest.tip_velocity  # the tip's velocity at rest (the friction's aim)
        self.half_span[j] = 0.5 * (p.substeps - 1) * rest.fields["opt.timestep"]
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
        self.friction_any, self.feedforward_any, self.keep_any = self._any

    # ------------------------------------------------------------------ the period

    def _sel(self, rows: np.ndarray) -> np.ndarray | slice:
        """The index of ``rows`` into the group's arrays (:func:`~fuzzy_foaic.plants.provider.row_selector`)."""
        return row_selector(rows, len(self.plants))

    def observe(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f_e, x, f_raw)`` of ``rows`` (:meth:`PlantBatch.observe`)."""
        sd, rot, tip = self.physics.sensor_state(rows)
        count = len(rows)
        forces = np.ascontiguousarray(self.physics.friction_forces(rows)) if self.friction_any else np.zeros((count, 4))
        f_e, x_n = np.empty(count), np.empty(count)
        observe_rows(rows, sd, rot, tip, forces, self.force_adr, self.accel_adr, self.tool_mass, self.normal, self.friction_on,
                     self.directions, self.offset, self.fn, not self.curved, self.wrist, f_e, x_n)  # fmt: skip
        if self.curved:  # the depth in the true workpiece along its local normal
            x_n = np.array([self.plants[j].tip_normal_position() for j in rows.tolist()])
        return f_e, x_n, self.wrist[self._sel(rows)]

    def command(self, rows: np.ndarray, x_c: np.ndarray) -> np.ndarray:
        """The inner loop's torques of ``rows`` towards ``x_c`` [m along n]: ``(len(rows), nv)``."""
        self.x_c[self._sel(rows)] = x_c
        qpos, qvel = self.physics.joint_state(rows)
        qr = self._joint_reference(rows, x_c) if self.arm else (x_c - self.joint_offset[rows])[:, None]
        a_cmd = np.empty(qr.shape)
        pd_rows(rows, qr, qpos, qvel, self.q_ref_prev, self.v_ref_prev, self.started, self.kp, self.kd, self.period_s, a_cmd)
        tau = self.physics.inverse_dynamics(rows, a_cmd)
        add_damping(rows, tau, qvel, self.damping, self.compensate)
        if self.feedforward_any and (ff := self.feedforward[rows]).any():
            # J^T n f of the wrist reading observed this period; on a workpiece the normal has just
            # moved (the target's), and the plant reads its force along it from its own data
            k = np.nonzero(ff)[0]
            if self.curved:
                for i in k.tolist():
                    tau[i] += self.plants[int(rows[i])].contact_feedforward()
            else:
                w = rows[k]
                jac = self.physics.tip_jacobians(w, qpos[k])
                tau[k] += feedforward_torques(jac, self.ff_normal[w] * self.wrist[w, None])
        return tau

    def _joint_reference(self, rows: np.ndarray, x_c: np.ndarray) -> np.ndarray:
        """The arms' joint references: one damped-least-squares step (:meth:`DampedLeastSquaresIK._solve_axis`)
        from each world's last reference towards the tip on the wall at ``x_c``, logging the path
        error first (:meth:`ArmPlant._log_path_plane`)."""
        count = len(rows)
        sel = self._sel(rows)
        t_now = self.time_s[sel]
        if self.curved:
            targets = [self.plants[j].workpiece_target(float(x), float(t)) for j, x, t in zip(rows.tolist(), x_c.tolist(), t_now.tolist())]
            listed = rows.tolist()
            target = np.array([tg for tg, _ in targets])
            axis = np.array([n for _, n in targets])
            self.normal[rows] = axis
            self.friction_normal[rows] = [self.plants[j].friction_normal for j in listed]
            return self._ik_step(rows, target, axis)
        if len(self.paths) == 1 and (count == 1 or t_now.min() == t_now.max()):  # one stroke, one clock: one y
            path, stage = self.paths[0]
            py = np.full(count, path.y(float(t_now[0]), stage))
        else:
            strokes = self.path_of[rows].tolist()
            py = np.array([self.paths[g][0].y(float(t), self.paths[g][1]) for g, t in zip(strokes, t_now.tolist())])
        tip, tip_axis = self.physics.tip_state(rows)
        target = np.empty((count, 3))
        plane_targets(rows, x_c, py, tip, tip_axis, self.time_s, self.surface_x, self.height, self.path_log, self.path_count,
                      target)  # fmt: skip
        return self._ik_step(rows, target, self.axis[sel])

    def _ik_step(self, rows: np.ndarray, target: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """One damped-least-squares step of every world of ``rows`` towards the tip at
        ``target`` (len(rows), 3) [m, world] with the tool axis ``axis`` (len(rows), 3)
        (:meth:`DampedLeastSquaresIK._solve_axis`, one iteration, no clipping)."""
        sel = self._sel(rows)
        pose, jac = self.physics.frame_kinematics(rows, self.q_ik[sel])  # Pinocchio's kinematics per world
        ik_rows(rows, pose, jac, target, axis, self.lambda2, self.tolerance, self.q_ik, self._scratch)
        return self.q_ik[sel]

    def advance(self, rows: np.ndarray, tau: np.ndarray) -> None:
        """Set ``k_e`` and aim the friction (:func:`~fuzzy_foaic.plants.friction.aim_rows`), run
        the physics of ``rows`` with the torques ``tau`` (one period) and read what the next period's
        observation needs (:func:`~fuzzy_foaic.plants.row_kernels.after_step`)."""
        ph = self.physics
        listed = rows.tolist()
        sel = self._sel(rows)
        midpoints = (ph.time[sel] + self.half_span[sel]).tolist()  # where ``k_e`` is taken [s]
        solref0 = np.asarray(self._solref0(listed, midpoints), dtype=float)
        lit = np.empty(len(rows), dtype=bool)
        set_solref(rows, solref0, self.solref_damping, ph.solref)
        aim_rows(rows, self.fn, self.friction_on, self.mu, self.vel6, self.friction_normal, self.directions, ph.gear, ph.bias,
                 ph.range, lit)  # fmt: skip
        ph.step(rows, tau)
        if self.keep_any:  # what the plant's own wrist reading reads (its friction's aim)
            for k in np.nonzero(lit)[0].tolist():
                j = listed[k]
                if self.keep_directions[j]:
                    self.plants[j].tip_friction.hold(self.directions[j])
        after_step(rows, ph.contact_force(rows), ph.tip_velocity(rows), ph.time[rows], self.period_s, self.dt, self.fn, self.vel6,
                   self.time_s, self.reset_flag)  # fmt: skip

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

    def finish(self, j: int) -> None:
        """Give world ``j``'s plant the path log the single run would have kept (for its path metrics)."""
        if self.arm and not self.curved:  # a workpiece's plant kept its own log
            c = int(self.path_count[j])
            self.plants[j].keep_path_log([tuple(row) for row in self.path_log[j, :c].tolist()])
