"""Plants: MuJoCo is the truth, Pinocchio (built from the SAME MJCF) is the controller's model.

A plant owns the simulator; the strategies never see it. Per control period
``T`` the loop (:mod:`fuzzy_foaic.bench.loop`) reads :meth:`Plant.observed_force`,
asks the strategy for the offset, gives the commanded tip position along the
normal to :meth:`Plant.command` (inner loop: computed torque + joint PD, the
torque held for the period), then :meth:`Plant.advance` runs the physics
substeps, rewriting the surface stiffness ``k_e(t)`` before each.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..assets import models_dir
from ..scenario import Scenario, ScenarioError
from .ik import DampedLeastSquaresIK
from .robots import scene_file
from .surface import CompliantSurface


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
        self.model = mujoco.MjModel.from_xml_path(str(mj_file))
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
        self._force_adr = self.model.sensor_adr[self.model.sensor(self.force_sensor).id]
        self._accel_adr = self.model.sensor_adr[self.model.sensor(self.accel_sensor).id]
        self._site_id = self.model.site(self.sensor_site).id
        accel = self.model.sensor(self.accel_sensor)
        self._accel_site_id = int(accel.objid[0])
        self._tip_id = self.model.site(self.tip_site).id
        self._tool_id = self.model.body(self.tool_body).id
        self._tool_mass = float(self.model.body_subtreemass[self._tool_id])
        self.friction = scenario.surface.friction
        self._vel6 = np.zeros(6)
        self.normal = np.array(self.normal_world(), dtype=float)  # (3,) unit, into the surface
        self._normal_tuple = tuple(self.normal.tolist())
        self.surface_point = np.array(self.surface_point_world(), dtype=float)  # (3,) on the true surface
        self._surface_offset = float(self.normal @ self.surface_point)
        self._setup()
        self.reset()

    def _setup(self) -> None:
        """Per-plant set-up once the model is loaded, before the first :meth:`reset` (default: none)."""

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
        mujoco.mj_forward(m, d)
        self.time_s = 0.0
        self._mujoco_reset = False
        # views into MjData, fetched once (the hot path runs every physics step)
        self._xfrc = d.xfrc_applied[self._tool_id]
        self._tip_xpos = d.site_xpos[self._tip_id]
        self._tool_xipos = d.xipos[self._tool_id]
        self._friction_on = False
        self._q_ref_prev: np.ndarray | None = None
        self._v_ref_prev = np.zeros(m.nv)
        self.x_c = self.reference_position

    def tip_normal_position(self) -> float:
        """Tip coordinate along ``n`` relative to the true surface [m] (> 0: penetrating)."""
        px, py, pz = self._tip_xpos.tolist()
        nx, ny, nz = self._normal_tuple
        return px * nx + py * ny + pz * nz - self._surface_offset

    def contact_force(self) -> float:
        """True normal contact force [N] (MuJoCo's contact solution): what the metrics use."""
        return self.surface.normal_force(self.data)

    def observed_force(self) -> float:
        """Normal force from the wrist sensor [N], tool weight and inertia removed.

        The force sensor gives the force the parent exerts on the tool subtree,
        the accelerometer (at the tool's centre of mass) its proper acceleration
        ``a - g``, each in its site's frame: the contact force on the tool is
        ``m_tool (a - g) - F_sensor``, and the pressing force is minus its
        component along ``n``. Written in plain floats (it runs every period).
        """
        d = self.data
        sd = d.sensordata
        fa, aa = self._force_adr, self._accel_adr
        fx, fy, fz = sd[fa : fa + 3].tolist()
        ax, ay, az = sd[aa : aa + 3].tolist()
        f_n = _along(self._normal_tuple, d.site_xmat[self._site_id].tolist(), fx, fy, fz)
        a_n = _along(self._normal_tuple, d.site_xmat[self._accel_site_id].tolist(), ax, ay, az)
        return f_n - self._tool_mass * a_n

    def command(self, x_c: float) -> None:
        """Inner loop: computed torque + joint PD towards the tip at ``x_c`` [m] along ``n``."""
        self.x_c = x_c
        d = self.data
        q_ref = self.joint_reference(x_c, self.time_s)
        if self._q_ref_prev is None:
            self._q_ref_prev = q_ref
        v_ref = (q_ref - self._q_ref_prev) / self.period_s
        a_ref = (v_ref - self._v_ref_prev) / self.period_s
        self._q_ref_prev = q_ref
        self._v_ref_prev = v_ref
        q, v = d.qpos, d.qvel
        a_cmd = a_ref + self.kd * (v_ref - v) + self.kp * (q_ref - q)
        tau = pin.rnea(self.pin_model, self.pin_data, q, v, a_cmd)
        if self.joint_damping is not None:
            tau = tau + self.joint_damping * v
        d.ctrl[:] = tau

    MAX_VALUE = 1e10
    """MuJoCo's ``mjMAXVAL``: a larger control is refused as unstable (``mjWARN_BADCTRL``)."""

    def command_is_finite(self) -> bool:
        """The torque is finite and below ``mjMAXVAL`` (MuJoCo would silently zero it)."""
        return max(map(abs, self.data.ctrl.tolist())) < self.MAX_VALUE  # False for nan too

    def advance(self) -> None:
        """Run the physics for one control period, the surface stiffness following ``k_e(t)``."""
        m, d = self.model, self.data
        surf = self.scenario.surface
        for _ in range(self.substeps):
            self.surface.set(surf.stiffness(d.time), surf.damping_n_s_per_m)
            if self.friction:
                self._apply_friction()
            mujoco.mj_step(m, d)
        self.time_s += self.period_s
        if d.time < self.time_s - 0.5 * m.opt.timestep:
            # MuJoCo resets the state (and its clock) when it detects an instability
            self._mujoco_reset = True

    FRICTION_SMOOTHING_M_S = 1e-3
    """Below this tangential speed [m/s] the Coulomb friction is smoothed (``v / sqrt(v^2 + v_eps^2)``)."""

    def _apply_friction(self) -> None:
        """Tangential Coulomb friction ``-mu f_n v_t / |v_t|`` at the tool tip, as an external force.

        MuJoCo's own friction rows inherit the surface's very soft impedance (the
        price of the N/m normal stiffness) and give almost no friction, so the
        polishing friction is modelled explicitly: it acts on the tool body at
        the tip, where the wrist sensor sees it like a real contact force.
        Plain float arithmetic: this runs every physics step.
        """
        d = self.data
        xfrc = self._xfrc
        if d.ncon == 0:
            if self._friction_on:
                xfrc[:] = 0.0
                self._friction_on = False
            return
        f_n = self.surface.normal_force(d)
        if f_n <= 0.0:
            xfrc[:] = 0.0
            return
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self._tip_id, self._vel6, 0)
        _, _, _, vx, vy, vz = self._vel6.tolist()
        nx, ny, nz = self._normal_tuple
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        gain = -self.friction * f_n / math.sqrt(tx * tx + ty * ty + tz * tz + self.FRICTION_SMOOTHING_M_S**2)
        fx, fy, fz = gain * tx, gain * ty, gain * tz
        px, py, pz = self._tip_xpos.tolist()
        cx, cy, cz = self._tool_xipos.tolist()
        rx, ry, rz = px - cx, py - cy, pz - cz
        xfrc[:] = (fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)
        self._friction_on = True

    def diverged(self) -> bool:
        """MuJoCo detected an instability: it then resets the state and its clock, which
        :meth:`advance` notices. (A non-finite state shows in the forces, checked by the loop.)"""
        return self._mujoco_reset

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
    Joint references by damped-least-squares IK."""

    model_file = "polishing_scene.xml"
    pinocchio_file = "puma560.xml"
    home_key = "home"
    #: tool orientation: its z axis along world +x (into the surface)
    tool_rotation = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

    def _setup(self) -> None:
        self._ik = DampedLeastSquaresIK(self.pin_model, self.tip_site, iterations=200, axis_only=True)
        self._target_buf = np.zeros(3)
        self._surface_x = float(self.surface_point[0])

    def normal_world(self) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0])

    def surface_point_world(self) -> np.ndarray:
        g = self.model.geom(self.surface_geom)
        centre = self.model.body(g.bodyid[0]).pos + g.pos
        return np.array([centre[0] - g.size[0], centre[1], centre[2]])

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
        self._q_ik = self._ik.solve(self._target(x_c, t), self.tool_rotation, self._q_ik, clip=False)
        return self._q_ik


class ExampleRobotArmPlant(ArmPlant):
    """An example-robot-data arm (UR5, Panda) in the same polishing task, its scene built from
    the package's URDF (:mod:`fuzzy_foaic.robots`) for MuJoCo and Pinocchio alike."""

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
