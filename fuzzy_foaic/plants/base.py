"""The plant base class: MuJoCo is the truth, Pinocchio (built from the SAME MJCF) is the controller's model.

A plant owns the simulator; the strategies never see it. Per control period
``T`` the loop (:mod:`fuzzy_foaic.bench.loop`) reads :meth:`Plant.observed_force`,
asks the strategy for the offset, gives the commanded tip position along the
normal to :meth:`Plant.command` (inner loop: computed torque + joint PD, the
torque held for the period), then :meth:`Plant.advance` runs the physics
substeps, the surface stiffness ``k_e`` and the friction's actuators set for the period.

The plants themselves: :mod:`~fuzzy_foaic.plants.onedof` (the 1-DOF slider),
:mod:`~fuzzy_foaic.plants.arm` (the arms polishing a wall or a workpiece); which one a scenario
names: :mod:`~fuzzy_foaic.plants.factory`.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..scenario import Scenario, ScenarioError
from .friction import ACTUATORS as FRICTION_ACTUATORS
from .friction import TipFriction, add_tip_friction
from .inner_loop import feedforward_torques, pd_acceleration
from .models import model_path, scaled_pinocchio_model
from .rest import RestState, scene_workspace
from .surface import CompliantSurface, add_contact_sensors
from .warp_model import BATCHABLE, structure_key
from .wrist import wrist_readings

_STRUCTURES: dict[int, tuple[mujoco.MjModel, str]] = {}
"""The structure digest of each compiled scene a plant copied (by the compiled model's id; the model
kept with it): a plant edits only fields that may differ between the worlds of one batch model."""
_COMPILED: dict[tuple, mujoco.MjModel] = {}
"""Each scene compiled in this process, by plant class, file (path, size, mtime), tool tip and
friction actuators: a study's many plants copy it (``mj_copyModel``) instead of compiling again."""
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


def tip_jacobian(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray) -> np.ndarray:
    """Frame ``frame_id``'s translational Jacobian (3, nv) [world axes, ``LOCAL_WORLD_ALIGNED``] of
    ``model`` at the joints ``q`` (``data`` its workspace: any data of the model gives the same numbers)."""
    return pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)[:3]  # (6,) where nv = 1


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

    def __init__(self, scenario: Scenario, shared_data: bool = False) -> None:
        self.scenario = scenario
        timing, plant = scenario.timing, scenario.plant
        mj_file, pin_file = self.model_files(scenario)
        scene = self._load_model(mj_file)
        self.shares_data = shared_data and not self.reads_own_data
        """The plant computed its rest state (:attr:`rest`) in its scene's shared model copy and
        ``MjData``, which the next plant of the scene overwrites: a world of a batch, whose model
        values and state live in the batch from then on (``shared_data``, where the plant's own
        code does not read its data each period: :attr:`reads_own_data`). Its own per-period
        methods and its model and data are then not to be used."""
        if self.shares_data:
            self.model, self.data = scene_workspace(scene)
        else:  # its own copy (it edits it: time step, friction loss, solref) and data
            self.model = copy.copy(scene)
            self.data = mujoco.MjData(self.model)
        self.model.opt.timestep = timing.physics_dt_s
        self.model.dof_frictionloss[:] *= plant.coulomb_friction_scale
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
        self._friction = (
            TipFriction(self.model, self.data, self.tip_site, self.friction, self.surface.velocity_adr)
            if self.friction
            else None
        )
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
        """The compiled scene of ``mj_file`` (the arms edit the workpiece's geom first), compiled once
        per process for each file and friction setting (shared: the plant edits a copy)."""
        stat = mj_file.stat()
        key = (type(self), str(mj_file), stat.st_size, stat.st_mtime_ns, self.tip_site, self.scenario.surface.friction > 0.0)
        model = _COMPILED.get(key)
        if model is None:
            spec = mujoco.MjSpec.from_file(str(mj_file))
            self._add_instruments(spec)
            if len(_COMPILED) >= 16:
                _COMPILED.clear()
            model = _COMPILED[key] = spec.compile()
        return self._scene_of(model)

    def _scene_of(self, compiled: mujoco.MjModel) -> mujoco.MjModel:
        """Keep ``compiled`` as the plant's scene (the source of :attr:`structure`); returns it."""
        self._source_model = compiled
        return compiled

    @property
    def compiled_scene(self) -> mujoco.MjModel:
        """The compiled scene this plant's model is a copy of (shared by the plants of one scene; not to be edited)."""
        return self._source_model

    @property
    def structure(self) -> str:
        """A digest of the MuJoCo model's structure
        (:func:`~fuzzy_foaic.plants.warp_model.structure_key`): worlds of one structure share one
        batch model, their models differing only in per-world fields. Computed once per compiled
        scene (the plant's edits are all per-world fields)."""
        source = self._source_model
        cached = _STRUCTURES.get(id(source))
        if cached is None or cached[0] is not source:
            if len(_STRUCTURES) >= 64:
                _STRUCTURES.clear()
            cached = _STRUCTURES[id(source)] = (source, structure_key(source))
        return cached[1]

    def _add_instruments(self, spec: mujoco.MjSpec) -> None:
        """What the scene's file leaves to the plant: the surface's contact-force and the tip's
        velocity sensors (:func:`~fuzzy_foaic.plants.surface.add_contact_sensors`) and, with
        ``surface.friction > 0``, the tip's friction actuators after the motors."""
        add_contact_sensors(spec, self.surface_geom, self.tip_site)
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

    @property
    def start_position(self) -> float:
        """Where the tip starts, at rest, along the normal [m]: ``x_r - plant.start_offset_m``."""
        return self.reference_position - self.scenario.plant.start_offset_m

    def reference_at(self, t: float) -> float:
        """The reference the strategy's offset adds to at ``t`` [s] [m along n]: ``x_r``, or on a
        ``ramp`` approach ``x_r`` less the distance still to go (:meth:`PlantParams.approach_left_m`)."""
        return self.reference_position - self.scenario.plant.approach_left_m(t)

    @property
    def reads_own_data(self) -> bool:
        """The plant's own code reads its ``MjData`` every period (a force-based normal estimate;
        an arm's workpiece, :class:`~fuzzy_foaic.plants.arm.ArmPlant`): in a batch, its data is
        written from the batch after each period."""
        return self.scenario.surface.normal_estimate != "nominal"

    def reset(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.initial_qpos(self.start_position)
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
        # wrist_readings' arguments, a stack of one world (views of MjData and the friction's aim)
        f = self._friction
        self._normal_lane, self._pressing = np.zeros((1, 3)), np.zeros(1)
        self._wrist_lanes = (
            d.sensordata[None], self._force_adr, self._accel_adr, np.full(1, self._tool_mass), self._sensor_xmat[None],
            self._normal_lane, np.full(1, f is not None), f.force_lane if f is not None else np.zeros((1, 4)),
            f.direction_lane if f is not None else np.zeros((1, 4, 3)), self._pressing,
        )  # fmt: skip
        self._qpos, self._qvel = d.qpos, d.qvel  # views: MjData's attribute access makes a new one each time
        self._damping_torque = np.zeros(m.nv)
        """Buffer of the joint damping's torque ``D v`` [N m or N] that the computed torque adds."""
        self._periods = 0
        """Control periods advanced since :meth:`reset` (keys the contact-force cache)."""
        self._fn_period = 0
        self._fn = self.surface.normal_force(d)  # the first period's, read at rest
        self._q_ref_prev: list[float] | None = None
        self._v_ref_prev = [0.0] * m.nv
        self.x_c = self.start_position
        state = np.empty(mujoco.mj_stateSize(m, _INTEGRATION))
        mujoco.mj_getState(m, d, state, _INTEGRATION)
        va = self.surface.velocity_adr
        fields = {f: getattr(m, f).copy() for f in BATCHABLE}
        fields["opt.timestep"] = m.opt.timestep
        self.rest = RestState(state, fields, self._fn, d.sensordata[va : va + 3].copy(), self.observed_force())
        """The world at rest (what a batch's row starts from; read before a shared data is overwritten)."""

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
        reading with the polishing friction added back): :func:`~fuzzy_foaic.plants.wrist.wrist_readings`
        on a stack of one, the batched engine's own loop.
        """
        self._normal_lane[0] = self._normal_tuple
        wrist_readings(*self._wrist_lanes)
        return float(self._pressing[0])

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
        period (:func:`~fuzzy_foaic.plants.inner_loop.pd_acceleration`, joint by joint on plain
        floats: the batched engine's function, on one world).
        """
        self.x_c = x_c
        q, v = self._qpos, self._qvel
        qr = self.joint_reference(x_c, self.time_s).tolist()
        q1 = qr if self._q_ref_prev is None else self._q_ref_prev
        t, kp, kd = self.period_s, self.kp, self.kd
        v_ref, a_cmd = [], []
        for a, a1, vp, vv, qq in zip(qr, q1, self._v_ref_prev, v.tolist(), q.tolist()):  # joint by joint
            vr, ac = pd_acceleration(a, a1, vp, qq, vv, kp, kd, t)
            v_ref.append(vr)
            a_cmd.append(ac)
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
        ``f_s`` [N] at the tip, at the world's joints (:meth:`feedforward_torque`)."""
        return self.feedforward_torque(self.data.qpos, self.observed_force())

    def feedforward_torque(self, q: np.ndarray, force_n: float) -> np.ndarray:
        """``J(q)^T n f`` (nv,) [N m or N]: the joint torques that balance a normal force ``force_n``
        [N] at the tip at the joints ``q`` (``J`` the tip's translational Jacobian in the world frame,
        Pinocchio's model; ``n`` the controller's normal): :func:`feedforward_torques` of one world,
        the form the batched engine applies to many."""
        return feedforward_torques(self.tip_jacobian(q)[None], (self.normal * force_n)[None])[0]

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The tip frame's translational Jacobian (3, nv) [m/rad or 1, world axes: Pinocchio's
        ``LOCAL_WORLD_ALIGNED``] on the controller's model at the joints ``q``."""
        return tip_jacobian(self.pin_model, self.pin_data, self._tip_frame, q)

    @property
    def tip_frame_id(self) -> int:
        """The tip site's frame in the controller's Pinocchio model."""
        return int(self._tip_frame)

    # ----------------------------------------------------------------- views for the batched engine

    @property
    def sensor_addresses(self) -> tuple[int, int]:
        """Where the wrist force sensor's and the accelerometer's readings (3 each, the sensor
        frame) start in ``data.sensordata``."""
        return int(self._force_adr), int(self._accel_adr)

    @property
    def site_ids(self) -> tuple[int, int]:
        """The MuJoCo ids of the wrist sensor's site and of the tool tip's site."""
        return int(self._site_id), int(self._tip_id)

    @property
    def tool_mass_kg(self) -> float:
        """The sensed tool's mass [kg] (its subtree's): what the wrist reading's inertia term scales."""
        return self._tool_mass

    @property
    def observed_normal(self) -> tuple[float, float, float]:
        """The unit normal [world] the observed force is taken along (the controller's)."""
        return self._normal_tuple

    @property
    def friction_normal(self) -> tuple[float, float, float]:
        """The TRUE unit surface normal [world] at the tip, whose tangent plane the friction acts in."""
        return self._friction_normal

    @property
    def surface_offset_m(self) -> float:
        """``n . p`` [m] of a point ``p`` of the true flat surface: the tip's normal coordinate is ``n . x`` less it."""
        return self._surface_offset

    @property
    def tip_friction(self) -> TipFriction | None:
        """The polishing friction's actuators, ``None`` without friction."""
        return self._friction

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
