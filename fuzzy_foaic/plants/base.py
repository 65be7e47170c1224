"""Plants: MuJoCo is the truth, Pinocchio (built from the SAME MJCF) is the controller's model.

A plant owns the simulator; the strategies never see it. Per control period
``T`` the loop (:mod:`fuzzy_foaic.bench.loop`) reads :meth:`Plant.observed_force`,
asks the strategy for the offset, gives the commanded tip position along the
normal to :meth:`Plant.command` (inner loop: computed torque + joint PD, the
torque held for the period), then :meth:`Plant.advance` runs the physics
substeps, the surface stiffness ``k_e`` and the friction's actuators set for the period.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..assets import models_dir
from ..scenario import Scenario, ScenarioError
from .friction import ACTUATORS as FRICTION_ACTUATORS
from .friction import TipFriction, add_tip_friction
from .ik import DampedLeastSquaresIK
from .robots import scene_file
from .shapes import Workpiece, make_shape
from .surface import CompliantSurface

WORKPIECE_FIELDS = (
    "shape",
    "radius_m",
    "cylinder_length_m",
    "tilt_error_deg",
    "freeform_heights_m",
    "freeform_y_range_m",
    "freeform_z_range_m",
)
"""The ``[surface]`` keys that shape the workpiece's geom (with the stroke start and ``location_error_m``)."""
_WORKPIECE_MODELS: dict[tuple, tuple] = {}
"""Compiled workpiece scenes of this process, by scenario geometry (a run copies its model)."""


def model_path(file_name: str) -> Path:
    """Path of a model file in ``models/``; a clear error if it is missing."""
    path = models_dir() / file_name
    if not path.is_file():
        raise ScenarioError(f"plant.model: model file {path} not found")
    return path


def scaled_pinocchio_model(path: Path, mass_scale: float) -> pin.Model:
    """Pinocchio's model of the MJCF with every body's mass and inertia times ``mass_scale``."""
    model = pin.buildModelFromMJCF(str(path))
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(mass_scale * inertia.mass, inertia.lever.copy(), mass_scale * inertia.inertia)
    return model


class Plant(ABC):
    """MuJoCo simulation + Pinocchio computed-torque inner loop + compliant surface.

    Subclasses name their model elements and map a commanded tip position along
    the surface normal to joint references (:meth:`joint_reference`).
    """

    model_file: str
    pinocchio_file: str | None = None
    """The arm's own MJCF for Pinocchio when ``model_file`` is a scene that includes it."""
    surface_geom = "surface"
    tool_body = "tool"
    sensor_site = "ft_sensor"
    force_sensor = "ft_force"
    accel_sensor = "ft_accel"
    tip_site = "tool_tip"

    @classmethod
    def model_files(cls, scenario: Scenario) -> tuple[Path, Path]:
        """(MuJoCo model, Pinocchio model) files: ``model_file`` and ``pinocchio_file`` in ``models/``."""
        return model_path(cls.model_file), model_path(cls.pinocchio_file or cls.model_file)

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        timing, plant = scenario.timing, scenario.plant
        mj_file, pin_file = self.model_files(scenario)
        self.model = self._load_model(mj_file)
        self.model.opt.timestep = timing.physics_dt_s
        self.model.dof_frictionloss[:] *= plant.coulomb_friction_scale
        self.data = mujoco.MjData(self.model)
        self.pin_model = scaled_pinocchio_model(pin_file, plant.model_mass_scale)
        self.pin_data = self.pin_model.createData()
        if self.pin_model.nv != self.model.nv:
            raise ScenarioError(f"plant.model: Pinocchio has {self.pin_model.nv} dofs, MuJoCo {self.model.nv}")
        self.surface = CompliantSurface(self.model, self.surface_geom, self.tool_body)
        self.period_s = timing.period_s
        self.substeps = timing.substeps
        self.kp, self.kd = plant.kp, plant.kd
        self.joint_damping = self.model.dof_damping.copy() if plant.compensate_joint_damping else None
        self.force_feedforward = plant.force_feedforward
        self._force_adr = self.model.sensor_adr[self.model.sensor(self.force_sensor).id]
        self._accel_adr = self.model.sensor_adr[self.model.sensor(self.accel_sensor).id]
        self._site_id = self.model.site(self.sensor_site).id
        accel = self.model.sensor(self.accel_sensor)
        self._accel_site_id = int(accel.objid[0])
        self._tip_id = self.model.site(self.tip_site).id
        self._tool_id = self.model.body(self.tool_body).id
        self._tool_mass = float(self.model.body_subtreemass[self._tool_id])
        self.friction = scenario.surface.friction
        self._friction = TipFriction(self.model, self.data, self.tip_site, self.friction) if self.friction else None
        """The polishing friction's actuators (:mod:`fuzzy_foaic.plants.friction`), ``None`` without friction."""
        self._check_model_layout()
        self.normal = np.array(self.normal_world(), dtype=float)  # (3,) unit, into the surface
        self._normal_tuple = tuple(self.normal.tolist())
        self._friction_normal = self._normal_tuple
        """The TRUE surface normal at the tip (the friction acts in its tangent plane); the plane's is fixed."""
        self.surface_point = np.array(self.surface_point_world(), dtype=float)  # (3,) on the true surface
        self._surface_offset = float(self.normal @ self.surface_point)
        self._tip_frame = self.pin_model.getFrameId(self.tip_site)
        self._setup()
        self.reset()

    def _check_model_layout(self) -> None:
        """The model's layout the hot path relies on: actuators ``0 .. nv - 1`` drive the joints in
        dof order (:meth:`command` writes ``ctrl[:nv]``), the friction's
        (:data:`~fuzzy_foaic.plants.friction.ACTUATORS`) follow them, the force sensor and the
        accelerometer share one frame (:meth:`observed_force` rotates
        ``F_sensor - m_tool (a - g)`` into the world once), and the tip is on the sensed tool (the
        friction added back to the wrist reading acts there)."""
        m, nv = self.model, self.model.nv
        if m.site_bodyid[self._site_id] != m.site_bodyid[self._accel_site_id] or not np.array_equal(
            m.site_quat[self._site_id], m.site_quat[self._accel_site_id]
        ):
            raise ScenarioError(
                f"plant.model: sites {self.sensor_site!r} and {m.site(self._accel_site_id).name!r} "
                "(force sensor, accelerometer) must be on one body with one orientation"
            )
        motors = m.actuator_trntype[:nv] == mujoco.mjtTrn.mjTRN_JOINT
        in_order = motors.all() and m.nu >= nv and (m.jnt_dofadr[m.actuator_trnid[:nv, 0]] == np.arange(nv)).all()
        if not in_order or m.nu != nv + (len(FRICTION_ACTUATORS) if self._friction is not None else 0):
            raise ScenarioError(f"plant.model: its first {nv} actuators must be the joint motors, in dof order")
        body = int(m.site_bodyid[self._tip_id])
        sensed = int(m.site_bodyid[self._site_id])
        while body not in (sensed, 0):
            body = int(m.body_parentid[body])
        if body != sensed:
            raise ScenarioError(f"plant.model: site {self.tip_site!r} must be on the body of {self.sensor_site!r} or below")

    def _setup(self) -> None:  # noqa: B027 (an optional hook, not abstract)
        """Per-plant set-up once the model is loaded, before the first :meth:`reset` (default: none)."""

    def _load_model(self, mj_file: Path) -> mujoco.MjModel:
        """The MuJoCo model of ``mj_file`` (the arms edit the workpiece's geom first)."""
        spec = mujoco.MjSpec.from_file(str(mj_file))
        self._add_friction(spec)
        return spec.compile()

    def _add_friction(self, spec: mujoco.MjSpec) -> None:
        """With ``surface.friction > 0``: the tip's friction actuators, after the motors."""
        if self.scenario.surface.friction > 0.0:
            add_tip_friction(spec, self.tip_site)

    # ----------------------------------------------------------------- per plant

    @abstractmethod
    def normal_world(self) -> np.ndarray:
        """Unit surface normal ``n`` in the world frame, pointing into the surface."""

    @abstractmethod
    def surface_point_world(self) -> np.ndarray:
        """A point of the true surface face in the world frame [m]."""

    @abstractmethod
    def initial_qpos(self, x_start: float) -> np.ndarray:
        """Joint positions with the tip at normal coordinate ``x_start`` [m], at rest."""

    @abstractmethod
    def joint_reference(self, x_c: float, t: float) -> np.ndarray:
        """Joint references for the tip at normal coordinate ``x_c`` [m] at time ``t`` [s]."""

    # ----------------------------------------------------------------- common

    @property
    def reference_position(self) -> float:
        """``x_r``: the estimated surface along the normal [m] (true surface at 0)."""
        return self.scenario.surface.location_error_m

    def reset(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.initial_qpos(self.reference_position)
        d.qvel[:] = 0.0
        self.surface.set(self.scenario.surface.stiffness(0.0), self.scenario.surface.damping_n_s_per_m)
        if self._friction is not None:
            self._friction.off()
        mujoco.mj_forward(m, d)
        self.time_s = 0.0
        self._mujoco_reset = False
        # views into MjData, fetched once (the hot path runs every control period)
        self._tip_xpos = d.site_xpos[self._tip_id]
        self._motor_ctrl = d.ctrl[: m.nv]
        self._sensor_xmat = d.site_xmat[self._site_id]  # also the accelerometer's orientation
        self._sensordata = d.sensordata
        self._qpos, self._qvel = d.qpos, d.qvel  # views: MjData's attribute access makes a new one each time
        self._damping_torque = np.zeros(m.nv)
        """Buffer of the joint damping's torque ``D v`` [N m or N] that the computed torque adds."""
        self._periods = 0
        """Control periods advanced since :meth:`reset` (keys the contact-force cache)."""
        self._fn_period = -1
        self._fn = 0.0
        self._q_ref_prev: list[float] | None = None
        self._v_ref_prev = [0.0] * m.nv
        self.x_c = self.reference_position

    def tip_normal_position(self) -> float:
        """Tip coordinate along ``n`` relative to the true surface [m] (> 0: penetrating)."""
        px, py, pz = self._tip_xpos.tolist()
        nx, ny, nz = self._normal_tuple
        return px * nx + py * ny + pz * nz - self._surface_offset

    def contact_force(self) -> float:
        """True normal contact force [N] (MuJoCo's contact solution): what the metrics use.

        Read once per period from MuJoCo's constraint forces (cached until the next :meth:`advance`)."""
        if self._fn_period != self._periods:
            self._fn = self.surface.normal_force(self.data)
            self._fn_period = self._periods
        return self._fn

    def observed_force(self) -> float:
        """Normal force from the wrist sensor [N], tool weight and inertia removed.

        The force sensor gives the force the parent exerts on the tool subtree,
        the accelerometer (at the tool's centre of mass) its proper acceleration
        ``a - g``, both in the tool's frame (their sites share it): the contact force on the tool is
        ``m_tool (a - g) - F_sensor``, and the pressing force is minus its
        component along ``n``. ``F_sensor`` is :meth:`wrist_force_world`'s (MuJoCo's
        reading with the polishing friction added back). Written in plain floats
        (it runs every period).
        """
        sd = self._sensordata
        fa, aa = self._force_adr, self._accel_adr
        fx, fy, fz = sd[fa : fa + 3].tolist()
        ax, ay, az = sd[aa : aa + 3].tolist()
        n, m = self._normal_tuple, self._tool_mass
        pressing = _along(n, self._sensor_xmat.tolist(), fx - m * ax, fy - m * ay, fz - m * az)
        if self._friction is not None:
            pressing -= self._friction.force_along(n)
        return pressing

    def wrist_force_world(self) -> np.ndarray:
        """The wrist force sensor's reading (3,) [N], rotated into the world frame: the force the
        flange exerts on the tool. MuJoCo's sensor misses the polishing friction, which its
        actuators apply through the joints (:mod:`fuzzy_foaic.plants.friction`); it is added
        back, as the tool would carry it to a real sensor."""
        d = self.data
        f = d.site_xmat[self._site_id].reshape(3, 3) @ d.sensordata[self._force_adr : self._force_adr + 3]
        if self._friction is not None:
            f -= self._friction.force_world()
        return f

    def command(self, x_c: float) -> None:
        """Inner loop: computed torque + joint PD towards the tip at ``x_c`` [m] along ``n``.

        ``tau = RNEA(q, v, a_ref + k_d (v_ref - v) + k_p (q_ref - q))`` on the controller's
        model, the reference velocity and acceleration by backward differences over the
        period. The joint-space arithmetic is in plain floats (a handful of joints: cheaper
        than numpy calls, and the same operations in the same order).
        """
        self.x_c = x_c
        q, v = self._qpos, self._qvel
        qr = self.joint_reference(x_c, self.time_s).tolist()
        q1 = qr if self._q_ref_prev is None else self._q_ref_prev
        t, kp, kd = self.period_s, self.kp, self.kd
        v_ref = [(a - b) / t for a, b in zip(qr, q1)]
        a_cmd = [
            (vr - vp) / t + kd * (vr - vv) + kp * (a - qq)
            for a, vr, vp, vv, qq in zip(qr, v_ref, self._v_ref_prev, v.tolist(), q.tolist())
        ]
        self._q_ref_prev = qr
        self._v_ref_prev = v_ref
        tau = pin.rnea(self.pin_model, self.pin_data, q, v, np.array(a_cmd))
        if self.joint_damping is not None:
            tau += np.multiply(self.joint_damping, v, out=self._damping_torque)
        if self.force_feedforward:
            tau += self.contact_feedforward()
        self._motor_ctrl[:] = tau

    @property
    def joint_torque(self) -> np.ndarray:
        """The joint motors' torques (nv,) [N m or N; the 1-DOF's slider: N] commanded for this
        period (a view of ``data.ctrl``, whose further entries drive the friction actuators)."""
        return self._motor_ctrl

    def contact_feedforward(self) -> np.ndarray:
        """``J(q)^T n f_s`` (nv,) [N m or N]: the joint torques that balance the sensor's normal force
        ``f_s`` [N] at the tip (``J`` the tip's translational Jacobian in the world frame, Pinocchio's model)."""
        fid = self._tip_frame
        jac = pin.computeFrameJacobian(self.pin_model, self.pin_data, self.data.qpos, fid, pin.LOCAL_WORLD_ALIGNED)
        return jac[:3].T @ (self.normal * self.observed_force())

    MAX_VALUE = 1e10
    """MuJoCo's ``mjMAXVAL``: a larger control is refused as unstable (``mjWARN_BADCTRL``)."""

    def command_is_finite(self) -> bool:
        """The torque is finite and below ``mjMAXVAL`` (MuJoCo would silently zero it)."""
        return max(map(abs, self._motor_ctrl.tolist())) < self.MAX_VALUE  # False for nan too

    def advance(self) -> None:
        """Run the physics for one control period (``substeps`` MuJoCo steps, one ``mj_step`` call).

        Like the joint torque, the surface stiffness is held over the period, at
        ``k_e`` of the period's midpoint (the mean of per-substep values to second
        order: ``k_e`` moves by at most ``T max|dk_e/dt|``, 5 N/m, within a period of
        the paper's surface). The polishing friction is MuJoCo's, every substep
        (:mod:`fuzzy_foaic.plants.friction`); its actuators are aimed and scaled here,
        from the period's normal force and the tip's velocity.
        """
        m, d = self.model, self.data
        surf = self.scenario.surface
        midpoint = d.time + 0.5 * (self.substeps - 1) * m.opt.timestep
        self.surface.set(surf.stiffness(midpoint), surf.damping_n_s_per_m)
        if self._friction is not None:
            self._friction.update(self.contact_force(), self._friction_normal)
        mujoco.mj_step(m, d, self.substeps)
        self._periods += 1
        self.time_s += self.period_s
        if d.time < self.time_s - 0.5 * m.opt.timestep:
            # MuJoCo resets the state (and its clock) when it detects an instability
            self._mujoco_reset = True

    def diverged(self) -> bool:
        """MuJoCo detected an instability: it then resets the state and its clock, which
        :meth:`advance` notices. (A non-finite state shows in the forces, checked by the loop.)"""
        return self._mujoco_reset

    def path_metrics(self, t: np.ndarray, contact_stage_s: float) -> dict:
        """Tangential path metrics over the tracking stage: ``path_error_rms_m``
        and ``tool_axis_error_rms_deg``; none for a plant without a path (the 1-DOF)."""
        return {"path_error_rms_m": None, "tool_axis_error_rms_deg": None}

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by name."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out


class OneDofPlant(Plant):
    """The 1-DOF slider of section 4.2 (``models/onedof.xml``): the joint is the tip's x."""

    model_file = "onedof.xml"

    def normal_world(self) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0])

    def surface_point_world(self) -> np.ndarray:
        g = self.model.geom(self.surface_geom)
        return np.array([g.pos[0] - g.size[0], 0.0, 0.0])

    def _setup(self) -> None:
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        tip_at_zero = float(d.site_xpos[self.model.site(self.tip_site).id][0])
        self._offset = tip_at_zero - float(self.surface_point[0])
        """Tip normal coordinate at ``q = 0`` [m]: the joint is the tip's x minus this."""

    def initial_qpos(self, x_start: float) -> np.ndarray:
        return np.array([x_start - self._offset])

    def joint_reference(self, x_c: float, t: float) -> np.ndarray:
        return np.array([x_c - self._offset])


class ArmPlant(Plant):
    """An arm polishing a vertical surface (normal world +x): force along x, motion in y and z,
    the tool's axis held along +x (its roll left free: a ball tip is symmetric about it).
    Joint references by damped-least-squares IK.

    With ``surface.shape`` other than ``plane`` (or a tilted plane) the workpiece of
    :mod:`fuzzy_foaic.plants.shapes` replaces the wall (``docs/polishing.md``): the strokes run
    on its surface, the force and the tool axis follow the controller's local normal, and the
    tip's normal coordinate is its depth in the true workpiece."""

    model_file = "polishing_scene.xml"
    pinocchio_file = "puma560.xml"
    home_key = "home"
    #: tool orientation: its z axis along world +x (into the surface)
    tool_rotation = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

    NORMAL_ESTIMATE_MIN_N = 1.0
    """``normal_estimate = "force"``: below this contact force [N] the estimate is not updated."""
    SLIDING_MIN_M_S = 1e-3
    """``normal_estimate = "force_compensated"``: below this tangential tip speed [m/s] the friction's
    direction is unknown (stick) and the estimate is held."""
    NORMAL_SPEED_RATIO_MAX = 0.1
    """``normal_estimate = "force_compensated"``: above this ratio of the tip's speed along the
    normal to its tangential speed (5.7 degrees out of the tangent plane) the estimate is held."""

    def _setup(self) -> None:
        self._ik = DampedLeastSquaresIK(self.pin_model, self.tip_site, iterations=200, axis_only=True)
        self._target_buf = np.zeros(3)
        self._surface_x = float(self.surface_point[0])
        self._path_log: list[tuple[float, float, float]] = []
        if self._workpiece is not None:
            # instance attributes shadow the flat wall's methods: the plane keeps its own code
            self.joint_reference = self._joint_reference_on_workpiece
            self.tip_normal_position = self._tip_depth
            self._rotation_buf = np.zeros((3, 3))
            self._depth_key: tuple | None = None
            self._vel6 = np.zeros(6)  # the tip's (angular, linear) velocity, world frame

    # -- the workpiece (docs/polishing.md): the flat wall keeps the MJCF's box; any other shape, or a
    # tilted wall, replaces the surface geom through MjSpec before compiling.

    def _load_model(self, mj_file: Path) -> mujoco.MjModel:
        surf = self.scenario.surface
        self._workpiece: Workpiece | None = None
        if surf.shape == "plane" and surf.tilt_error_deg == 0.0:
            return super()._load_model(mj_file)
        path = self.scenario.path
        key = (str(mj_file), self.surface_geom, path.start_y_m, path.height_z_m, surf.location_error_m)
        key += tuple(getattr(surf, f) for f in WORKPIECE_FIELDS) + (surf.friction > 0.0,)
        cached = _WORKPIECE_MODELS.get(key)
        if cached is None:
            cached = self._build_workpiece_model(mj_file)
            if len(_WORKPIECE_MODELS) >= 8:
                _WORKPIECE_MODELS.clear()
            _WORKPIECE_MODELS[key] = cached
        model, self._workpiece, self._nominal = cached
        return copy.copy(model)  # the plant edits its model (time step, friction, solref)

    def _build_workpiece_model(self, mj_file: Path) -> tuple[mujoco.MjModel, Workpiece, Workpiece]:
        """(compiled model, true workpiece, nominal workpiece) for the scenario's surface."""
        surf = self.scenario.surface
        spec = mujoco.MjSpec.from_file(str(mj_file))
        geom = spec.geom(self.surface_geom)
        mount = geom.parent
        if not np.allclose(mount.quat, [1.0, 0.0, 0.0, 0.0]) or not np.allclose(geom.quat, [1.0, 0.0, 0.0, 0.0]):
            raise ScenarioError("surface.shape: the scene's surface must be an unrotated box facing +x")
        box_centre = np.array(mount.pos) + np.array(geom.pos)
        path = self.scenario.path
        start = np.array([box_centre[0] - geom.size[0], path.start_y_m, path.height_z_m])
        try:
            shape = make_shape(surf)
        except ValueError as exc:
            raise ScenarioError(f"surface.{exc}") from None
        true, nominal = Workpiece.true_and_nominal(shape, start, surf)
        half = math.radians(surf.tilt_error_deg) / 2.0
        mount.pos = start.tolist()
        mount.quat = [math.cos(half), 0.0, 0.0, math.sin(half)]
        if surf.shape == "plane":  # the same box, turned about the start point
            geom.pos = (box_centre - start).tolist()
        elif surf.shape == "cylinder":
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.size = [surf.radius_m, surf.cylinder_length_m / 2.0, 0.0]
            geom.pos = [surf.radius_m, 0.0, 0.0]
        elif surf.shape == "sphere":
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [surf.radius_m, 0.0, 0.0]
            geom.pos = [surf.radius_m, 0.0, 0.0]
        else:
            verts, faces = shape.mesh()
            spec.add_mesh(name="workpiece", uservert=verts.ravel().tolist(), userface=faces.ravel().tolist())
            geom.type = mujoco.mjtGeom.mjGEOM_MESH
            geom.meshname = "workpiece"
            geom.pos = [0.0, 0.0, 0.0]
        self._add_friction(spec)
        return spec.compile(), true, nominal

    def normal_world(self) -> np.ndarray:
        if self._workpiece is not None:
            return self._nominal.normal(0.0, 0.0)
        return np.array([1.0, 0.0, 0.0])

    def surface_point_world(self) -> np.ndarray:
        if self._workpiece is not None:
            return self._workpiece.origin.copy()
        g = self.model.geom(self.surface_geom)
        centre = self.model.body(g.bodyid[0]).pos + g.pos
        return np.array([centre[0] - g.size[0], centre[1], centre[2]])

    def _path_coordinates(self, t: float) -> tuple[float, float]:
        """Surface coordinates ``(s, v)`` [m] of the stroke at time ``t``: ``s`` along the strokes
        from their start (the triangle wave of :class:`~fuzzy_foaic.scenario.schema.PathParams`)."""
        path = self.scenario.path
        return path.y(t, self.scenario.timing.contact_stage_s) - path.start_y_m, 0.0

    def controller_normal(self, s: float, v: float) -> np.ndarray:
        """The normal (3,) the controller uses at ``(s, v)``: its nominal model's, or with
        ``normal_estimate = "force"`` or ``"force_compensated"`` the smoothed direction of the
        measured contact force (:meth:`_update_normal_estimate`)."""
        if self.scenario.surface.normal_estimate != "nominal":
            return self._normal_estimate
        return self._nominal.normal(s, v)

    def measured_contact_force(self) -> np.ndarray:
        """Contact force on the tool (3,) [N] in the world from the wrist sensor and the tool's
        accelerometer: ``m_tool (a - g) - F_sensor`` (both rotated into the world)."""
        d = self.data
        aa = self._accel_adr
        a_w = d.site_xmat[self._accel_site_id].reshape(3, 3) @ d.sensordata[aa : aa + 3]
        return self._tool_mass * a_w - self.wrist_force_world()

    def _update_normal_estimate(self) -> None:
        """One step of the force-based normal estimate, from the wrist sensor and accelerometer;
        with ``force_compensated``, the sliding friction taken off first (:meth:`_without_sliding_friction`)."""
        f = self.measured_contact_force()
        if self.scenario.surface.normal_estimate == "force_compensated":
            f = self._without_sliding_friction(f)
            if f is None:  # not clearly sliding: the estimate is held
                return
        mag = float(np.linalg.norm(f))
        if mag < self.NORMAL_ESTIMATE_MIN_N:
            return
        a = self.scenario.surface.normal_filter_coefficient
        n = (1.0 - a) * self._normal_estimate - a * f / mag  # the contact pushes out of the surface
        self._normal_estimate = n / np.linalg.norm(n)

    def _without_sliding_friction(self, f: np.ndarray) -> np.ndarray | None:
        """``f`` (3,) [N, world] without its component along the tip's velocity (the arm's
        kinematics, ``J(q) v``), or ``None`` when the tip is not clearly sliding.

        A tip sliding on the surface moves in its TRUE tangent plane, so the true normal is
        orthogonal to that velocity and the sliding friction opposes it: the projection removes
        the friction and keeps the normal force. (Removing the component along the velocity
        projected on the ESTIMATE's tangent plane would also remove the estimate's error along the
        sliding direction, which could then never be corrected.) Only while the tip clearly
        slides: its tangential speed (against the current estimate) at least
        :attr:`SLIDING_MIN_M_S`, and its speed along the normal at most
        :attr:`NORMAL_SPEED_RATIO_MAX` of it. In stick the friction has no known direction, and a
        velocity along the normal (the first touch, the force controller moving in or out) would
        tilt the projection by ``atan(v_n / v_t)``: the estimate is then held."""
        vel = self._vel6
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tip_id, vel, 0)
        v = vel[3:]
        n = self._normal_estimate
        v_n = float(v @ n)
        v_t = float(np.linalg.norm(v - v_n * n))
        if v_t < self.SLIDING_MIN_M_S or abs(v_n) > self.NORMAL_SPEED_RATIO_MAX * v_t:
            return None
        t = v / float(np.linalg.norm(v))
        return f - (f @ t) * t

    def _tip_depth(self) -> float:
        """Depth of the tip inside the TRUE workpiece along its local normal [m] (> 0: penetrating)."""
        return self._true_depth()[0]

    def _true_depth(self) -> tuple[float, np.ndarray]:
        """``(depth, inward normal)`` of the tip on the true workpiece, kept for an unchanged tip
        position (the observation and the next command see the same state)."""
        key = tuple(self._tip_xpos.tolist())
        if key != self._depth_key:
            self._depth_key = key
            self._depth = self._workpiece.depth(self._tip_xpos)
        return self._depth

    def _path_point_and_normal(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The path's point (3,) [m] on the nominal surface at ``t`` and the controller's normal there."""
        s, v = self._path_coordinates(t)
        return self._nominal.point(s, v), self.controller_normal(s, v)

    def _target_on_workpiece(self, x_c: float, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) [m] and tool axis (3,) for the normal coordinate ``x_c`` at ``t``: the
        nominal surface point of the path plus ``x_c - x_r`` along the controller's normal."""
        p_path, n = self._path_point_and_normal(t)
        return p_path + (x_c - self.reference_position) * n, n

    def _joint_reference_on_workpiece(self, x_c: float, t: float) -> np.ndarray:
        tgt, n = self.workpiece_target(x_c, t)
        rot = self._rotation_buf
        rot[:, 2] = n
        self._q_ik = self._ik.solve(tgt, rot, self._q_ik, clip=False)
        return self._q_ik

    def workpiece_target(self, x_c: float, t: float) -> tuple[np.ndarray, np.ndarray]:
        """On a workpiece, all of the joint reference but its IK step: the tip target (3,) [m] and
        the tool axis (3,) for ``x_c`` at ``t``; updates the controller's normal (the observed force
        is taken along it), the true normal the friction acts in, and the path log. (The batched
        engine calls it, then steps the IK of many worlds at once.)"""
        if self.scenario.surface.normal_estimate != "nominal":
            self._update_normal_estimate()
        p_path, n = self._path_point_and_normal(t)
        tgt = p_path + (x_c - self.reference_position) * n
        self.normal[:] = n
        self._normal_tuple = tuple(n.tolist())  # the observed force is taken along it
        n_true = self._true_depth()[1]
        self._friction_normal = tuple(n_true.tolist())  # physics: the true local normal, not the controller's
        self._log_path(t, p_path, n_true)
        return tgt, n

    def _log_path(self, t: float, p_path, n_true) -> None:
        """Record the tangential error of the tip from the path point ``p_path`` and the tool axis'
        cosine to the true inward normal ``n_true`` at the tip (plain floats: every period)."""
        px, py, pz = self._tip_xpos.tolist()
        ex, ey, ez = px - p_path[0], py - p_path[1], pz - p_path[2]
        nx, ny, nz = n_true
        en = ex * nx + ey * ny + ez * nz
        r = self.data.site_xmat[self._tip_id]
        cos_axis = float(r[2]) * nx + float(r[5]) * ny + float(r[8]) * nz
        self._path_log.append((t, ex * ex + ey * ey + ez * ez - en * en, cos_axis))

    def path_metrics(self, t: np.ndarray, contact_stage_s: float) -> dict:
        """``path_error_rms_m``: rms over the tracking stage of the tip's distance from the path
        point on the nominal surface, in the true surface's tangent plane; ``tool_axis_error_rms_deg``:
        rms angle between the tool axis and the true inward normal at the tip."""
        rows = [r for r in self._path_log if r[0] >= contact_stage_s]
        if not rows:
            return super().path_metrics(t, contact_stage_s)
        arr = np.array(rows)
        angles = np.degrees(np.arccos(np.clip(arr[:, 2], -1.0, 1.0)))
        return {
            "path_error_rms_m": float(np.sqrt(np.mean(np.maximum(arr[:, 1], 0.0)))),
            "tool_axis_error_rms_deg": float(np.sqrt(np.mean(angles * angles))),
        }

    def _target(self, x_c: float, t: float) -> np.ndarray:
        """Tip position (3,) [m] in the world for the normal coordinate ``x_c`` at time ``t``."""
        path = self.scenario.path
        tgt = self._target_buf
        tgt[0] = self._surface_x + x_c
        tgt[1] = path.y(t, self.scenario.timing.contact_stage_s)
        tgt[2] = path.height_z_m
        return tgt

    def initial_qpos(self, x_start: float) -> np.ndarray:
        self._ik.iterations = 200
        seed = self.model.key(self.home_key).qpos.copy()
        self._path_log = []
        if self._workpiece is not None:
            self._normal_estimate = self._nominal.normal(0.0, 0.0)
            tgt, n = self._target_on_workpiece(x_start, 0.0)
            self.normal[:] = n
            self._normal_tuple = tuple(n.tolist())
            rot = self._rotation_buf
            rot[:, 2] = n
            q = self._ik.solve(tgt, rot, seed)
        else:
            q = self._ik.solve(self._target(x_start, 0.0), self.tool_rotation, seed)
        if self._ik.last_error > 1e-8:
            raise ScenarioError(f"path: the start pose is out of the arm's reach (IK error {self._ik.last_error:.2g})")
        # In the loop: one damped Newton step per period from the previous reference.
        # The target moves 0.2 mm a period; the step leaves a residual of ~1e-7 m,
        # taken up by the next step (the error is always to the absolute target).
        self._ik.iterations = 1
        self._q_ik = q
        return q.copy()

    def joint_reference(self, x_c: float, t: float) -> np.ndarray:
        # no clipping in the loop: a reference past a limit meets MuJoCo's joint limit
        tgt = self._target(x_c, t)
        self._log_path_plane(t, tgt)
        self._q_ik = self._ik.solve(tgt, self.tool_rotation, self._q_ik, clip=False)
        return self._q_ik

    def _log_path_plane(self, t: float, tgt: np.ndarray) -> None:
        """:meth:`_log_path` on the flat wall (normal +x): the error in y and z, the axis' x part."""
        _, py, pz = self._tip_xpos.tolist()
        ey, ez = py - float(tgt[1]), pz - float(tgt[2])
        self._path_log.append((t, ey * ey + ez * ez, float(self.data.site_xmat[self._tip_id, 2])))


class ExampleRobotArmPlant(ArmPlant):
    """An example-robot-data arm (UR5, Panda) in the same polishing task, its scene built from
    the package's URDF (:mod:`fuzzy_foaic.plants.robots`) for MuJoCo and Pinocchio alike."""

    arm = ""

    @classmethod
    def model_files(cls, scenario: Scenario) -> tuple[Path, Path]:
        path = scene_file(cls.arm)
        return path, path


class UR5Plant(ExampleRobotArmPlant):
    arm = "ur5"


class PandaPlant(ExampleRobotArmPlant):
    arm = "panda"


PLANT_TYPES: dict[str, type[Plant]] = {
    "onedof": OneDofPlant,
    "puma560": ArmPlant,
    "ur5": UR5Plant,
    "panda": PandaPlant,
}


def mujoco_model_file(scenario: Scenario) -> Path:
    """The MuJoCo model file of the scenario's plant."""
    return PLANT_TYPES[scenario.plant.model].model_files(scenario)[0]


def make_plant(scenario: Scenario) -> Plant:
    return PLANT_TYPES[scenario.plant.model](scenario)


def _along(n: tuple[float, float, float], rot9: list[float], x: float, y: float, z: float) -> float:
    """``n . (R v)`` for a row-major 3 x 3 ``R`` given as 9 floats."""
    nx, ny, nz = n
    r = rot9
    return (
        nx * (r[0] * x + r[1] * y + r[2] * z)
        + ny * (r[3] * x + r[4] * y + r[5] * z)
        + nz * (r[6] * x + r[7] * y + r[8] * z)
    )
