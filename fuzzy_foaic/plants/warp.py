"""The batched engine's physics on MuJoCo Warp: every world of a group in one device call (``--backend warp``).

:class:`WarpPhysics` is the ``warp`` backend's provider of the physics interface
(:class:`~fuzzy_foaic.plants.provider.Physics`) of a :class:`~fuzzy_foaic.plants.world_group.VectorGroup`:
the calls the CPU provider (:class:`~fuzzy_foaic.plants.physics.BatchPhysics`) makes into MuJoCo and
Pinocchio are device calls over all the group's worlds here (``docs/warp.md``):

- **the physics**: MuJoCo Warp's ``step``, ``substeps`` times a period, for every world at once
  (on CUDA captured once as a graph); the surface ``solref``, the torques and the friction
  actuators' aim written as batched model and data fields;
- **the inner loop's dynamics**: the computed torque ``M(q) a + C(q, v) v + g(q)`` from MuJoCo Warp's
  ``rne`` on the controller's model (the truth's with scaled masses, as Pinocchio's), plus the
  armature term Pinocchio's ``rnea`` has;
- **the IK's kinematics**: the tip frame's pose and Jacobian from MuJoCo Warp's ``kinematics`` on the
  controller's model.

What the strategies, the sensor stages, the guard, the IK's damped solve and the checks need comes
to the host each period (the reads ``docs/warp.md`` counts); they run there in float64 over arrays,
the CPU engine's arithmetic. The device computes in float32. A world whose plant code reads its
MuJoCo data (a workpiece's geometry and its force feed-forward, a force-based normal estimate) gets
the device's state copied into its host ``MjData`` each period. A diverging world's non-finite
state stops it as ``diverged``; one whose device buffers overflow, as ``device_overflow``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence

import numpy as np

from ..scenario import ScenarioError
from .arm import ArmPlant
from .base import Plant
from .warp_io import Gather, Scatter, assign_rows, capture, runs
from .warp_model import BatchedModel, controller_model
from .world_group import group_key

CONTACTS_PER_WORLD = 16
"""Contacts allotted to each world on the device (the arms touch the surface with one tip geom)."""
ROWS_PER_WORLD = 64
"""Constraint rows allotted to each world (one per frictionless contact, plus joint limits)."""


GRAPH_ENV = "FUZZY_FOAIC_WARP_GRAPH"
"""``off`` (or ``0``): step without a CUDA graph (``--graph off``); else capture one on CUDA."""
DETERMINISTIC_ENV = "FUZZY_FOAIC_WARP_DETERMINISTIC"
"""``off`` (or ``0``): MuJoCo Warp's default execution (``--deterministic off``); else ``opt.deterministic`` all."""
OVERFLOW_NAMES = {"NEFC": "constraint rows", "NJMAX_NNZ": "constraint rows", "BROADPHASE": "contacts", "NARROWPHASE": "contacts"}
"""MuJoCo Warp's per-world overflow flags (``Data.overflow``, ``OverflowType``) that stop a world, and what overflowed."""

_INITIALISED = False
"""Warp is initialised in this process (:func:`modules`)."""
_INIT_MESSAGE = ""
"""What Warp's native library printed while it started (its reason where no CUDA driver is found)."""


def switch(name: str) -> bool:
    """An on/off setting of the environment (:data:`GRAPH_ENV`, :data:`DETERMINISTIC_ENV`): on unless ``off`` or ``0``."""
    return os.environ.get(name, "on").strip().lower() not in ("off", "0")


def initialised() -> bool:
    """Warp was initialised in this process (a CUDA context may exist: no process may be forked from it)."""
    return _INITIALISED


class WarpUnavailable(ScenarioError):
    """MuJoCo Warp is not installed, or the asked device is absent (a one-line error of the command)."""


def modules():
    """``(warp, mujoco_warp)``, imported on first use (an optional extra: ``fuzzy_foaic[warp]``)."""
    try:
        import warp as wp

        wp.config.quiet = True  # no banner, no line per compiled module
        wp.config.log_level = getattr(wp, "LOG_WARNING", 30)
        import mujoco_warp as mjw
    except ImportError as exc:  # pragma: no cover - the test environment has the extra
        raise WarpUnavailable(
            f"--backend warp: MuJoCo Warp is not installed ({exc.name}); install the extra: pip install 'fuzzy_foaic[warp]'"
        ) from None
    global _INITIALISED
    if not _INITIALISED:
        _init_quietly(wp)
        _INITIALISED = True
    return wp, mjw


def _init_quietly(wp) -> None:
    """``wp.init()`` without the native library's lines on stderr (where no CUDA driver is installed, it
    says why), kept in :data:`_INIT_MESSAGE` for the error of an absent device (:func:`resolve_device`)."""
    global _INIT_MESSAGE
    saved = os.dup(2)
    with tempfile.TemporaryFile() as said:
        os.dup2(said.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        said.seek(0)
        _INIT_MESSAGE = _one_line(said.read().decode(errors="replace"))


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def _probe_reason() -> str:
    """What Warp's native library says as it starts in a fresh process (this one's Warp started by other code)."""
    probe = "import warp; warp.config.quiet = True; warp.init()"
    try:
        return _one_line(subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120).stderr)
    except (OSError, subprocess.SubprocessError):
        return ""


def resolve_device(device: str | None) -> str:
    """The Warp device for ``--device``: ``cpu``, ``cuda``, or (``None``) ``cuda`` where one is present."""
    wp, _ = modules()
    cuda = wp.get_cuda_device_count() > 0
    if device is None:
        return "cuda" if cuda else "cpu"
    if device not in ("cpu", "cuda"):
        raise WarpUnavailable(f"--device {device!r} is not allowed: choose cpu or cuda")
    if device == "cuda" and not cuda:
        said = _INIT_MESSAGE or _probe_reason()
        why = f"Warp: {said}" if said else "Warp found none"
        raise WarpUnavailable(f"--device cuda: no CUDA device is present ({why}); use --device cpu")
    return device


def warp_key(plant: Plant) -> tuple | None:
    """The device group a plant's world can join: its batch group (:func:`~fuzzy_foaic.plants.world_group.group_key`:
    its kind, its substeps and its model's structure)."""
    return group_key(plant)


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w, x, y, z) as row-major rotations ``(..., 9)``."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )  # fmt: skip


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
         a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]],
        axis=-1,
    )  # fmt: skip


class WarpPhysics:
    """The worlds of ``plants`` (one :func:`warp_key`) on a Warp device (module docstring): a
    :class:`~fuzzy_foaic.plants.provider.Physics`.

    Args:
        plants: the worlds' plants (built as a single run builds them), at rest: their models, their
            start and their physics steps (``opt.timestep`` and ``substeps``) are the worlds'.
        device: ``"cpu"`` or ``"cuda"`` (:func:`resolve_device`).
    """

    def __init__(self, plants: Sequence[Plant], device: str) -> None:
        wp, mjw = self._wp, self._mjw = modules()
        self.device = device
        p0 = plants[0]
        m0 = p0.model
        self.warp_key = warp_key(p0)
        self.plants: list[Plant] = list(plants)
        n = len(plants)
        self.nv = m0.nv
        self.geom = p0.surface.geom_id
        self.substeps = p0.substeps
        f0 = p0.tip_friction
        self.friction_rows = f0.rows if f0 is not None else None
        with wp.ScopedDevice(device):
            structure = self.warp_key[-1]  # the controller's copies share it: only their masses differ
            self.truth = BatchedModel(mjw, wp, [p.model for p in plants], key=structure)
            self.ctrl_model = BatchedModel(mjw, wp, [self._controller(p) for p in plants], key=structure)
            self.data = mjw.make_data(m0, nworld=n, nconmax=CONTACTS_PER_WORLD, njmax=ROWS_PER_WORLD)
            self.cdata = mjw.make_data(m0, nworld=n, nconmax=CONTACTS_PER_WORLD, njmax=ROWS_PER_WORLD)
        determinism = mjw.DeterminismType.ALL if switch(DETERMINISTIC_ENV) else mjw.DeterminismType.NONE
        self.truth.device_model.opt.deterministic = int(determinism)
        self.graph = device == "cuda" and switch(GRAPH_ENV)
        """Capture the substeps as a CUDA graph from the second period on (``--graph``; false after a failed capture)."""
        self.overflow = np.zeros(n, dtype=np.int64)
        """Each world's MuJoCo Warp overflow flags (:data:`OVERFLOW_NAMES`) since its load: non-zero stops it."""
        self._overflow_mask = sum(int(getattr(mjw.OverflowType, f)) for f in OVERFLOW_NAMES)
        self._ch, self._held, self._io = {}, {}, {}  # the controller's inputs, a held state, the syncs (``warp_io``)
        self.armature = np.array([p.model.dof_armature for p in plants])
        self.ctrl = np.zeros((n, m0.nu))
        self.time = np.array([p.data.time for p in plants])
        """Each world's physics clock [s], float64 as MuJoCo's ``d.time`` (the device's is float32)."""
        self.timestep = np.array([p.model.opt.timestep for p in plants])
        """Each world's physics step [s] (the clock's increments)."""
        host = self.truth.host  # the per-period fields, written by the group between the calls (views)
        self.solref = host["geom_solref"][:, self.geom]
        if self.friction_rows is not None:
            fr = self.friction_rows
            self.gear = host["actuator_gear"][:, fr, :3]
            self.bias = host["actuator_biasprm"][:, fr, 2]
            self.range = host["actuator_forcerange"][:, fr]
        else:  # no friction actuators: the interface's fields, of none
            self.gear, self.bias, self.range = np.zeros((n, 0, 3)), np.zeros((n, 0)), np.zeros((n, 0, 2))
        self.normal_force = np.zeros(n)
        """Each world's normal contact force on the surface [N] after its last period."""
        self.velocity = np.zeros((n, 3))
        """Each world's tip velocity [m/s, world] after its last period (with the friction model, which reads it)."""
        self.sensor_site, self.tip_site = p0.site_ids
        self.tip_body = int(m0.site_bodyid[self.tip_site])
        self.tip_root = int(m0.body_rootid[self.tip_body])
        self._ancestor = self._dof_ancestors(m0) if isinstance(p0, ArmPlant) else None
        self._dof_joint = m0.dof_jntid.copy()
        self.host: dict[str, np.ndarray] = {}
        """The host's copy of the device state (``qpos``, ``qvel``, ``sensordata``, the sites, the
        actuator forces: (worlds, ...) float64), refreshed by each :meth:`step`."""
        self.mirrored = np.array([p.reads_own_data for p in plants])
        self._graph = None
        self._warm = False
        for j, p in enumerate(plants):
            self._host_row(j, p)
        self._write_state(range(n), plants)

    @staticmethod
    def _controller(p: Plant):
        return controller_model(p.model, p.scenario.plant.model_mass_scale)

    def _dof_ancestors(self, m) -> np.ndarray:
        """(nv,) bool: the dof's joint moves the tip (its body is the tip's body or above it); all hinges."""
        out = np.zeros(m.nv, dtype=bool)
        chain, b = set(), self.tip_body
        while b > 0:
            chain.add(b)
            b = int(m.body_parentid[b])
        for dof in range(m.nv):
            out[dof] = int(m.dof_bodyid[dof]) in chain
        if not (m.jnt_type[m.dof_jntid] == 3).all():  # mjJNT_HINGE
            raise ValueError("WarpPhysics: the arm's joints must all be hinges")
        return out

    # ------------------------------------------------------------------ worlds in and out

    def load(self, j: int, p: Plant) -> None:
        """World ``j`` takes plant ``p`` at rest (its next run): its model's values and its state."""
        if warp_key(p) != self.warp_key:
            raise ValueError(f"WarpPhysics: a {type(p).__name__} of another model cannot join this device group")
        with self._wp.ScopedDevice(self.device):
            structure = self.warp_key[-1]
            self.truth.load(j, p.model, structure)
            self.ctrl_model.load(j, self._controller(p), structure)
        self.plants[j] = p
        self.armature[j] = p.model.dof_armature
        self.time[j] = p.data.time
        self.timestep[j] = p.model.opt.timestep
        self.ctrl[j] = 0.0
        self.mirrored[j] = p.reads_own_data
        self.overflow[j] = 0
        self._host_row(j, p)
        self._write_state([j], [p])

    def _host_row(self, j: int, p: Plant) -> None:
        """Row ``j`` of the host's copy of the device state, from the plant's data at rest."""
        d = p.data
        rows = {
            "qpos": d.qpos, "qvel": d.qvel, "sensordata": d.sensordata, "site_xpos": d.site_xpos,
            "site_xmat": d.site_xmat, "actuator_force": d.actuator_force,
        }  # fmt: skip
        for name, value in rows.items():
            if name not in self.host:
                self.host[name] = np.zeros((len(self.plants), *value.shape))
            self.host[name][j] = value
        self.normal_force[j] = p.contact_force()
        va = p.surface.velocity_adr
        self.velocity[j] = d.sensordata[va : va + 3]  # the tip's velocity at rest (the friction's aim)

    def _write_state(self, rows, plants) -> None:
        """The device state of ``rows`` from their plants' data (the others' kept)."""
        rows = list(rows)
        for name in ("qpos", "qvel", "qacc_warmstart", "ctrl"):
            assign_rows(getattr(self.data, name), rows, np.array([getattr(p.data, name) for p in plants]))

    def sensor_state(self, listed):
        h = self.host
        return h["sensordata"][listed], h["site_xmat"][listed, self.sensor_site], h["site_xpos"][listed, self.tip_site]

    def friction_forces(self, listed):
        if self.friction_rows is None:
            return np.zeros((len(listed), 4))
        return self.host["actuator_force"][listed][:, self.friction_rows]

    def joint_state(self, listed):
        return self.host["qpos"][listed], self.host["qvel"][listed]

    def tip_state(self, listed):
        return self.host["site_xpos"][listed, self.tip_site], self.host["site_xmat"][listed, self.tip_site, 2]

    def contact_force(self, rows):
        return self.normal_force[rows]

    def tip_velocity(self, rows):
        return self.velocity[rows]

    def tip_jacobians(self, listed, q):
        """The tip's translational Jacobian (n, 3, nv) [world axes] at ``q`` (n, nv): each world's
        plant on the host (Pinocchio, float64: the force feed-forward's)."""
        return np.array([self.plants[j].tip_jacobian(qk) for j, qk in zip(listed, q)]).reshape(len(listed), 3, -1)

    def warnings(self, j: int) -> dict[str, int]:
        """The host plant's own (MuJoCo Warp counts none: ``docs/warp.md``)."""
        return self.plants[j].warnings()

    def _controller_state(self, listed, qpos, qvel=None, qacc=None) -> None:
        """Write the controller data's ``qpos`` (and ``qvel``, ``qacc``) of ``listed``, in one upload of host
        copies (the other rows' values are never read back, so nothing comes from the device first)."""
        names = tuple(name for name, values in (("qpos", qpos), ("qvel", qvel), ("qacc", qacc)) if values is not None)
        for name, values in zip(names, (v for v in (qpos, qvel, qacc) if v is not None)):
            if name not in self._ch:
                self._ch[name] = np.zeros(getattr(self.cdata, name).shape)
            self._ch[name][listed] = values
        if names not in self._io:
            self._io[names] = Scatter(self._wp, [getattr(self.cdata, name) for name in names])
        self._io[names].write([self._ch[name] for name in names])

    def inverse_dynamics(self, listed, a_cmd):
        """MuJoCo Warp's ``rne`` on the controller's model, plus the motors' armature times ``a_cmd`` (Pinocchio's ``rnea`` has it)."""
        wp, mjw = self._wp, self._mjw
        qpos, qvel = self.joint_state(listed)
        self._controller_state(listed, qpos, qvel, a_cmd)
        m, c = self.ctrl_model.device_model, self.cdata
        with wp.ScopedDevice(self.device):
            mjw.kinematics(m, c)
            mjw.com_pos(m, c)
            mjw.com_vel(m, c)
            mjw.rne(m, c, flg_acc=True)
            bias = c.qfrc_bias.numpy()[listed].astype(float)
        return bias + self.armature[listed] * a_cmd

    def frame_kinematics(self, listed, q):
        """From MuJoCo Warp's ``kinematics`` on the controller's model: the tip site's pose, the joints' anchors and axes (hinges)."""
        wp, mjw = self._wp, self._mjw
        self._controller_state(listed, q)
        m, c = self.ctrl_model.device_model, self.cdata
        with wp.ScopedDevice(self.device):
            mjw.kinematics(m, c)
            if "frames" not in self._io:
                self._io["frames"] = Gather(wp, {f: getattr(c, f) for f in ("site_xpos", "site_xquat", "xanchor", "xaxis")})
            got = self._io["frames"].read()
            site = got["site_xpos"][listed, self.tip_site].astype(float)
            quat = got["site_xquat"][listed, self.tip_site].astype(float)
            anchor = got["xanchor"][listed].astype(float)
            axis = got["xaxis"][listed].astype(float)
        rot = _quat_to_mat(quat).reshape(-1, 3, 3)
        jnt = self._dof_joint
        ang = axis[:, jnt] * self._ancestor[None, :, None]  # (n, nv, 3) world
        lin = _cross(ang, site[:, None, :] - anchor[:, jnt])
        rt = np.transpose(rot, (0, 2, 1))
        jac6 = np.concatenate([rt @ np.transpose(lin, (0, 2, 1)), rt @ np.transpose(ang, (0, 2, 1))], axis=1)
        pose = np.zeros((len(listed), 4, 4))
        pose[:, :3, :3] = rot
        pose[:, :3, 3] = site
        pose[:, 3, 3] = 1.0
        return pose, jac6

    # ------------------------------------------------------------------ the period

    def step(self, rows: np.ndarray, tau: np.ndarray) -> None:
        """The per-period model fields (:attr:`solref`, the friction's aim) and ``tau`` as the motors'
        controls in one upload, ``substeps`` device steps of every world (the worlds not in ``rows``
        keep their state through device copies), then one read of the state (``_read``)."""
        wp = self._wp
        truth = self.truth
        pushed = ["geom_solref"]
        if self.friction_rows is not None:
            pushed += ["actuator_gear", "actuator_biasprm", "actuator_forcerange"]
        with wp.ScopedDevice(self.device):
            self.ctrl[rows, : self.nv] = tau
            d = self.data
            if "inputs" not in self._io:  # the model fields, then the torques: one upload
                self._io["inputs"] = Scatter(wp, [getattr(truth.device_model, f) for f in pushed] + [d.ctrl])
            self._io["inputs"].write([truth.host[f] for f in pushed] + [self.ctrl])
            held = np.ones(len(self.plants), dtype=bool)
            held[rows] = False
            if held.any():  # a world not in ``rows`` keeps its state (as the CPU engine's): copied on the device
                self._hold(d, None)
            d.overflow.zero_()  # the flags of this period's substeps (a device write)
            self._steps(truth.device_model, d, self.substeps)
            if held.any():
                self._hold(d, held)
            self._read(rows)
        for _ in range(self.substeps):
            self.time[rows] += self.timestep[rows]

    def _hold(self, d, held: np.ndarray | None) -> None:
        """Before the physics (``held`` ``None``): keep a device copy of the state; after: the ``held``
        worlds take it back, one device copy per run of consecutive rows (nothing comes to the host)."""
        wp = self._wp
        for f in ("qpos", "qvel", "qacc_warmstart"):
            arr = getattr(d, f)
            if held is None:
                if f not in self._held:
                    self._held[f] = wp.empty_like(arr)
                wp.copy(self._held[f], arr)
                continue
            w = int(np.prod(arr.shape[1:]))
            for start, stop in runs(held):
                wp.copy(arr, self._held[f], dest_offset=start * w, src_offset=start * w, count=(stop - start) * w)

    def _steps(self, m, d, substeps: int) -> None:
        """``substeps`` MuJoCo Warp steps of every world (on CUDA a graph captured on the second call; eager where it fails)."""
        wp, mjw = self._wp, self._mjw

        def body() -> None:
            for _ in range(substeps):
                mjw.step(m, d)

        if self._graph is None and self.graph and self._warm:
            self._graph = capture(wp, body)
            self.graph = self._graph is not None
        if self._graph is not None:
            wp.capture_launch(self._graph)
            return
        body()
        self._warm = True

    def _read(self, rows: np.ndarray) -> None:
        """After the physics: the state, sensors, sites and actuator forces of every world to the
        host; the normal force and the tip's velocity of ``rows``; the mirrored worlds' host data."""
        d = self.data
        h = self.host
        step_rows = rows
        if "state" not in self._io:  # all of it in one read, the contacts' arrays whole
            names = ["qpos", "qvel", "sensordata", "site_xpos", "actuator_force", "site_xquat", "overflow", "nacon"]
            names += ["cvel", "subtree_com"] if self.friction_rows is not None else []
            arrays = {f: getattr(d, f) for f in names} | {"efc_force": d.efc.force}
            arrays |= {f"contact_{f}": getattr(d.contact, f) for f in ("geom", "worldid", "efc_address")}
            self._io["state"] = Gather(self._wp, arrays)
        got = self._io["state"].read()
        for name in ("qpos", "qvel", "sensordata", "site_xpos", "actuator_force"):
            h[name][step_rows] = got[name][step_rows]
        h["site_xmat"][step_rows] = _quat_to_mat(got["site_xquat"][step_rows].astype(float))
        nworld = len(self.plants)
        self.overflow[step_rows] |= got["overflow"][step_rows] & self._overflow_mask  # any substep's (cleared before them)
        nacon = min(int(got["nacon"][0]), d.naconmax)  # beyond it, contacts were dropped (flagged)
        fn = np.zeros(nworld)
        if nacon:
            geom = got["contact_geom"][:nacon]
            world = got["contact_worldid"][:nacon]
            addr = got["contact_efc_address"][:nacon, 0]
            use = (addr >= 0) & ((geom[:, 0] == self.geom) | (geom[:, 1] == self.geom))
            force = got["efc_force"][world[use], addr[use]].astype(float)
            fn = np.bincount(world[use], weights=force, minlength=nworld)
        self.normal_force[step_rows] = fn[step_rows]
        if self.friction_rows is not None:
            cvel = got["cvel"][step_rows, self.tip_body].astype(float)
            com = got["subtree_com"][step_rows, self.tip_root].astype(float)
            ang, lin = cvel[:, :3], cvel[:, 3:]
            offset = h["site_xpos"][step_rows, self.tip_site] - com
            self.velocity[step_rows] = lin + _cross(ang, offset)
        for j in step_rows[self.mirrored[step_rows]].tolist():
            self._mirror(j)

    def faults(self, rows: np.ndarray) -> dict[int, str]:
        """The positions in ``rows`` of the worlds whose buffers overflowed on the device, with what
        overflowed (the stop reason's words; the world's numbers are no longer MuJoCo's)."""
        out = {}
        for k in np.nonzero(self.overflow[rows])[0].tolist():
            flags = int(self.overflow[rows[k]])
            what = sorted({name for f, name in OVERFLOW_NAMES.items() if flags & int(getattr(self._mjw.OverflowType, f))})
            out[k] = (f"MuJoCo Warp's buffer of {' and '.join(what)} overflowed (at most "
                      f"{self.data.naconmax // len(self.plants)} contacts and {self.data.njmax} constraint rows a world)")  # fmt: skip
        return out

    def _mirror(self, j: int) -> None:
        """World ``j``'s host ``MjData`` takes the device's state (for its plant's own code)."""
        d, h = self.plants[j].data, self.host
        d.qpos[:] = h["qpos"][j]
        d.qvel[:] = h["qvel"][j]
        d.sensordata[:] = h["sensordata"][j]
        d.site_xpos[:] = h["site_xpos"][j]
        d.site_xmat[:] = h["site_xmat"][j]
        d.actuator_force[:] = h["actuator_force"][j]
