"""The CPU physics of a batch: many worlds of one model structure on MuJoCo's own batch API, and their controller's Pinocchio calls.

:class:`BatchPhysics`, the ``mujoco`` backend's provider of the physics interface
(:class:`~fuzzy_foaic.plants.provider.Physics`), steps the worlds of one
:class:`~fuzzy_foaic.plants.world_group.VectorGroup` on
``mujoco.batch.Batch`` (MuJoCo's ``mjb_*`` calls, on its own thread pool): one shared model for the
group, whose per-world fields are *expanded* (one row per world: the physics step, every field of
:data:`~fuzzy_foaic.plants.warp_model.BATCHABLE` in which the worlds differ, and the fields the
plant rewrites each control period, the surface ``solref`` and the friction actuators' aim), and one
state row per world. MuJoCo documents the batch as bit-identical to a loop of ``mj_step`` over one
``MjData`` per world at any thread count, so each world's numbers are its single run's.

What the engine reads between the physics calls comes from *bound* arrays, ``(worlds, ...)`` views
refreshed by every call: the sensor data (the wrist sensor, the accelerometer, the surface's
contact force and the tip's velocity, :func:`~fuzzy_foaic.plants.surface.add_contact_sensors`),
the sites' poses, the actuators' forces, the joints' state and the clocks. A world whose plant code
reads its own ``MjData`` each period (a workpiece's geometry and its force feed-forward, a force-based
normal estimate: :attr:`Plant.reads_own_data <fuzzy_foaic.plants.base.Plant.reads_own_data>`) gets the fields that code reads written into its
``MjData`` after each call (:data:`MIRRORED`: state, sensors, sites, actuator forces, the clock).

The group's calls into Pinocchio, the controller's model (the computed torque's ``rnea`` and the IK
frame's kinematics), are here too, world by world: everything a
:class:`~fuzzy_foaic.plants.world_group.VectorGroup` asks of the simulators goes through this object
(the interface's other provider is MuJoCo Warp's, :class:`~fuzzy_foaic.plants.warp.WarpPhysics`).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch

from .base import Plant
from .controller_models import ControllerModels
from .friction import ACTUATORS as FRICTION_ACTUATORS
from .provider import row_selector
from .warp_model import BATCHABLE

PERIOD_FIELDS = ("geom_solref", "actuator_gear", "actuator_biasprm", "actuator_forcerange")
"""The model fields the engine writes each control period (surface stiffness, friction's aim)."""
PLANT_FIELDS = ("dof_frictionloss", "geom_solimp")
"""The fields of :data:`~fuzzy_foaic.plants.warp_model.BATCHABLE` a plant edits in its copy of a
compiled scene (besides the time step and :data:`PERIOD_FIELDS`): the only ones in which two plants
of one scene can differ."""
_BOUND = ("sensordata", "site_xpos", "site_xmat", "actuator_force")
"""The derived fields the engine reads after each call."""
MIRRORED = ("time", "qpos", "qvel", *_BOUND)
"""The fields a plant's own per-period code reads in its ``MjData`` (:attr:`Plant.reads_own_data <fuzzy_foaic.plants.base.Plant.reads_own_data>`): the
wrist reading, the tip's pose and velocity, the friction's forces, the joints (the feed-forward's
Jacobian), written from the batch after each call."""
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


class BatchPhysics:
    """The MuJoCo worlds of ``plants`` (one model structure: :func:`~fuzzy_foaic.plants.world_group.group_key`)
    in one ``mujoco.batch.Batch`` (module docstring): a :class:`~fuzzy_foaic.plants.provider.Physics`.

    Args:
        plants: the worlds' plants, at rest (their model and data are each world's start).
        threads: the batch's threads (1: the calling thread only).
    """

    def __init__(self, plants: Sequence[Plant], threads: int = 1) -> None:
        p0 = plants[0]
        m0 = p0.compiled_scene  # every value a world may differ in is expanded, set from its plant
        self.n = n = len(plants)
        self.batch = batch = Batch(m0, n, threads)
        friction = m0.nu > m0.nv
        self.scene = p0.compiled_scene
        fields = ["opt.timestep", *PLANT_FIELDS, "geom_solref"]
        if friction:
            fields += ["actuator_gear", "actuator_biasprm", "actuator_forcerange"]
        self.expanded = {f: batch.expand(f) for f in fields}
        """The per-world model fields; a world from another scene of the structure adds what it differs in."""
        self.solref = self.expanded["geom_solref"][:, p0.surface.geom_id]
        """(n, 2) views of each world's surface ``solref``."""
        if friction:
            rows = slice(m0.nu - len(FRICTION_ACTUATORS), m0.nu)
            self.gear = self.expanded["actuator_gear"][:, rows, :3]
            self.bias = self.expanded["actuator_biasprm"][:, rows, 2]
            self.range = self.expanded["actuator_forcerange"][:, rows]
            self.friction_rows = rows
        else:  # no friction actuators: the interface's fields, of none
            self.gear, self.bias, self.range = np.zeros((n, 0, 3)), np.zeros((n, 0)), np.zeros((n, 0, 2))
        self.time = batch.bind("time")
        self.qpos, self.qvel, self.ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
        bound = self.bound = {name: batch.bind(name) for name in MIRRORED}
        self.sensordata = bound["sensordata"]
        sensor_site, tip_site = p0.site_ids
        self.sensor_xmat = bound["site_xmat"][:, sensor_site]
        self.tip_xpos = bound["site_xpos"][:, tip_site]
        self.tip_xmat = bound["site_xmat"][:, tip_site]
        self.actuator_force = bound["actuator_force"]
        self.touch_adr = p0.surface.touch_adr
        self.velocity_adr = p0.surface.velocity_adr
        self.substeps = p0.substeps
        self.host = np.zeros(n, dtype=bool)
        self._mirrors: list[list] = [[] for _ in range(n)]
        """Each host world's ``MjData`` fields its plant's code reads, with the batch's arrays they are written from."""
        self.frame_id = p0.ik.frame_id if hasattr(p0, "ik") else None
        self.tip_frame = p0.tip_frame_id
        self.controllers = ControllerModels(n)
        """The worlds' controller models (the scaled masses; the IK's model too)."""
        self.plants: list[Plant] = list(plants)
        for j, p in enumerate(plants):
            self._load_row(j, p)
        batch.forward()

    def load(self, j: int, p: Plant) -> None:
        """World ``j`` takes plant ``p`` at rest (its next run): its model's values and its state."""
        self._load_row(j, p)
        self.batch.forward([j])

    def _load_row(self, j: int, p: Plant) -> None:
        fields = p.rest.fields  # its model's values (its model may be its scene's shared copy, since overwritten)
        if p.compiled_scene is not self.scene:  # a scene of the same structure: expand what it differs in
            for f in BATCHABLE:
                if f not in self.expanded and not np.array_equal(fields[f], getattr(self.batch.model, f)):
                    self.expanded[f] = self.batch.expand(f)  # every world keeps its value (the shared one)
        for f, values in self.expanded.items():
            values[j] = fields[f]
        self.batch.state[j] = p.rest.state  # its data may be its scene's shared one, since overwritten
        self.host[j] = p.reads_own_data
        self.any_host = bool(self.host.any())
        self._mirrors[j] = [(getattr(p.data, f), self.bound[f]) for f in MIRRORED if f != "time"] if self.host[j] else []
        if self.frame_id is not None and p.ik.model is not p.pin_model:
            raise ValueError("BatchPhysics: an arm's IK runs on its controller's model")
        self.controllers.load(j, p.pin_model)
        self.plants[j] = p

    def step(self, rows: np.ndarray, tau: np.ndarray) -> None:
        """``tau`` (len(rows), nv) as the motors' controls, then one control period of ``rows``
        (``substeps`` MuJoCo steps each, the model values written before held over it)."""
        nv = tau.shape[1]
        sel = row_selector(rows, self.n)
        self.ctrl[sel, :nv] = tau
        self.batch.step(None if isinstance(sel, slice) else rows, self.substeps)  # every world: no ids to check
        if not self.any_host:
            return
        for j in rows[self.host[rows]].tolist():
            self.plants[j].data.time = self.time[j]
            for view, values in self._mirrors[j]:
                view[...] = values[j]

    def sensor_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The worlds' sensor data ``(n, nsensordata)``, the sensor site's rotation (n, 9, row-major)
        and the tip's position (n, 3) [m, world]."""
        sel = row_selector(rows, self.n)
        return self.sensordata[sel], self.sensor_xmat[sel], self.tip_xpos[sel]

    def friction_forces(self, rows: np.ndarray) -> np.ndarray:
        """The friction actuators' forces (n, 4) [N] (a group's worlds all have them, or none is asked)."""
        return self.actuator_force[row_selector(rows, self.n)][:, self.friction_rows]

    def joint_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The worlds' ``qpos`` and ``qvel`` (n, nv) [rad or m, rad/s or m/s]."""
        sel = row_selector(rows, self.n)
        return self.qpos[sel], self.qvel[sel]

    def tip_state(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip's position (n, 3) [m, world] and its axis' world-x component (n,)."""
        sel = row_selector(rows, self.n)
        return self.tip_xpos[sel], self.tip_xmat[sel, 2]

    def inverse_dynamics(self, rows: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """The controller model's ``M(q) a + C(q, v) v + g(q)`` (n, nv) at each world's state for the
        accelerations ``a_cmd`` (n, nv) (Pinocchio's ``rnea``, the scaled masses: :mod:`.controller_models`)."""
        qpos, qvel = self.joint_state(rows)
        return self.controllers.rnea(rows, qpos, qvel, a_cmd)

    def frame_kinematics(self, rows: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The IK frame's placement (n, 4, 4) [m, world] and LOCAL Jacobian (n, 6, nv) at ``q`` (n, nv)
        (Pinocchio world by world, on a workspace shared by each kinematic structure: :mod:`.controller_models`)."""
        return self.controllers.frame_kinematics(rows, q, self.frame_id)

    def tip_jacobians(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The tip's translational Jacobian (n, 3, nv) [world axes] on the controller's model at ``q``
        (n, nv) (:func:`~fuzzy_foaic.plants.base.tip_jacobian`, world by world)."""
        return self.controllers.tip_jacobians(rows, q, self.tip_frame)

    def contact_force(self, rows: np.ndarray) -> np.ndarray:
        """The surface's normal contact force (len(rows),) [N] of the last physics step (its touch sensor)."""
        return self.sensordata[row_selector(rows, self.n), self.touch_adr]

    def tip_velocity(self, rows: np.ndarray) -> np.ndarray:
        """The tip's linear velocity (len(rows), 3) [m/s, world] of the last physics step."""
        a = self.velocity_adr
        return self.sensordata[row_selector(rows, self.n), a : a + 3]

    def warnings(self, j: int) -> dict[str, int]:
        """World ``j``'s MuJoCo warnings so far, by name (:meth:`Plant.warnings`)."""
        counts = self.batch.warning[j, :, 1]
        return {mujoco.mjtWarning(i).name: int(c) for i, c in enumerate(counts.tolist()) if c}

    def faults(self, rows: np.ndarray) -> dict[int, str]:
        """None: C MuJoCo grows its own buffers, and resets a diverging world itself (the group sees its clock)."""
        return {}
