"""The arms (PUMA 560, UR5, Panda) polishing a wall or a workpiece: the joint references by IK.

The flat wall keeps the MJCF's box; any other shape, or a tilted wall, replaces the surface geom
through MjSpec before compiling (``docs/polishing.md``).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from ..scenario import Scenario, ScenarioError
from .base import Plant
from .ik import DampedLeastSquaresIK
from .robots import scene_file
from .shapes import Workpiece, make_shape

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

    @property
    def reads_own_data(self) -> bool:
        """On a workpiece the geometry and the force feed-forward read the plant's data each
        period; on the flat wall only a force-based normal estimate does."""
        return self._workpiece is not None or super().reads_own_data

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
        return self._scene_of(model)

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
        self._add_instruments(spec)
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

    @property
    def ik(self) -> DampedLeastSquaresIK:
        """The damped-least-squares IK the joint references come from (one step a period)."""
        return self._ik

    @property
    def ik_reference(self) -> np.ndarray:
        """The IK's last joint reference (nv,) [rad]: the warm start of its next step."""
        return self._q_ik

    @property
    def surface_x_m(self) -> float:
        """World x of the flat wall's face [m] (its normal is world +x)."""
        return self._surface_x

    @property
    def workpiece(self) -> Workpiece | None:
        """The true workpiece that replaced the flat wall, ``None`` on the flat wall."""
        return self._workpiece

    def keep_path_log(self, rows: list[tuple[float, float, float]]) -> None:
        """Take ``rows`` ``(t [s], squared tangential error [m^2], cos of the tool axis' angle)`` as the
        path log :meth:`path_metrics` reads (the batched engine logs the flat wall's path itself)."""
        self._path_log = rows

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
        a = self.surface.velocity_adr
        v = self.data.sensordata[a : a + 3]  # the tip's velocity sensor (world frame)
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
