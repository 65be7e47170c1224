"""Many worlds' MuJoCo models as one MuJoCo Warp model: the fields that differ, batched per world.

MuJoCo Warp (``mujoco_warp``) keeps one model for all worlds of a device batch; a field can hold
one value per world (``put_model(..., batch_sizes=...)``) where its array spec allows. The worlds of
one :class:`~fuzzy_foaic.plants.warp.WarpPhysics` must therefore share every other field: the
model's structure (bodies, joints, geoms, meshes, sensors, actuators, options). :func:`structure_key`
says which worlds can share a model; :class:`BatchedModel` builds it and writes each world's values
of the batched fields (:data:`BATCHABLE`: what a study varies, and what the plant rewrites each
control period: the surface ``solref``, the friction actuators' aim).

The controller's model (:func:`controller_model`) is the truth's with the masses scaled by
``plant.model_mass_scale``, as Pinocchio's (``plants.models.scaled_pinocchio_model``): the same
MJCF, the same scale on every body's mass and rotational inertia.
"""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Sequence

import mujoco
import numpy as np

BATCHABLE = (
    "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_subtreemass", "body_inertia",
    "jnt_range", "dof_damping", "dof_frictionloss", "dof_armature",
    "geom_pos", "geom_quat", "geom_size", "geom_aabb", "geom_rbound", "geom_solref", "geom_solimp", "geom_friction",
    "geom_margin", "site_pos", "site_quat",
    "actuator_gear", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "actuator_ctrlrange",
)  # fmt: skip
"""The MuJoCo model fields that may differ between the worlds of one device model (one value per
world), besides ``opt.timestep``. Any other field must be equal (:func:`structure_key`)."""
_SKIPPED = frozenset({"names", "paths", "text_data", "name_bodyadr"})
_OPTION_SCALARS = (
    "tolerance", "ls_tolerance", "noslip_tolerance", "ccd_tolerance", "impratio", "o_margin", "integrator", "cone",
    "jacobian", "solver", "iterations", "ls_iterations", "noslip_iterations", "ccd_iterations", "disableflags",
    "enableflags", "disableactuator", "sdf_initpoints", "sdf_iterations",
)  # fmt: skip


_FIELDS: list[str] = []
"""The array fields of ``MjModel`` that :func:`structure_key` hashes (found once)."""


def _array_fields(model: mujoco.MjModel) -> list[str]:
    if not _FIELDS:
        batchable = set(BATCHABLE)
        for name in dir(model):
            if name.startswith("_") or name in _SKIPPED or name in batchable:
                continue
            if isinstance(getattr(model, name, None), np.ndarray):
                _FIELDS.append(name)
    return _FIELDS


def structure_key(model: mujoco.MjModel) -> str:
    """A digest of every field of ``model`` that worlds of one device model must share: all but
    :data:`BATCHABLE` and ``opt.timestep``."""
    h = hashlib.sha256()
    for name in _array_fields(model):
        value = np.ascontiguousarray(getattr(model, name))
        h.update(name.encode())
        h.update(str(value.shape).encode())
        h.update(value.tobytes())
    opt = model.opt
    for name in _OPTION_SCALARS:
        if hasattr(opt, name):
            h.update(f"{name}={getattr(opt, name)!r}".encode())
    h.update(np.asarray(opt.gravity).tobytes())
    return h.hexdigest()


def controller_model(model: mujoco.MjModel, mass_scale: float) -> mujoco.MjModel:
    """A copy of the truth ``model`` with every body's mass and rotational inertia scaled by
    ``mass_scale`` (the controller's model: what Pinocchio's scaled model holds)."""
    scaled = copy.copy(model)
    scaled.body_mass[:] = model.body_mass * mass_scale
    scaled.body_inertia[:] = model.body_inertia * mass_scale
    scaled.body_subtreemass[:] = model.body_subtreemass * mass_scale
    return scaled


class BatchedModel:
    """One MuJoCo Warp model for ``models`` (one per world, :func:`structure_key` equal).

    Every field of :data:`BATCHABLE` and ``opt.timestep`` hold one value per world, whether the
    worlds differ in it now or not: a world that takes another's place (the next episode of a
    vector environment) may differ in any of them, and the plant rewrites some each period. The
    host copy :attr:`host` of each field ``(n, ...)`` is what :meth:`push` sends to the device;
    :meth:`load` gives a world another model's values.
    """

    def __init__(self, mjw, wp, models: Sequence[mujoco.MjModel], key: str | None = None) -> None:
        m0 = models[0]
        self.key = key or structure_key(m0)
        for i, m in enumerate(models if key is None else ()):  # ``key``: the caller grouped them by it
            if structure_key(m) != self.key:
                raise ValueError(f"BatchedModel: world {i}'s model differs from world 0's beyond the batched fields")
        n = len(models)
        self.fields = BATCHABLE
        self.device_model = mjw.put_model(m0, batch_sizes={f: n for f in self.fields})
        self.host = {f: np.array(getattr(self.device_model, f).numpy()) for f in self.fields}
        self.timestep = np.array([m.opt.timestep for m in models])
        for j, m in enumerate(models):
            self._fill(j, m)
        self.push(self.fields)
        # the options are not put per world: a batched array in their place (the kernels index
        # every batched model array by ``world % len``)
        step = wp.array(self.timestep.astype(np.float32), dtype=wp.float32)
        step._is_batched = True
        self.device_model.opt.timestep = step

    def _fill(self, j: int, model: mujoco.MjModel) -> None:
        for f in self.fields:
            target = self.host[f]
            target[j] = np.asarray(getattr(model, f), dtype=float).reshape(target.shape[1:])

    def load(self, j: int, model: mujoco.MjModel, key: str | None = None) -> None:
        """World ``j`` takes ``model``'s values (its structure, or ``key``, must be this model's)."""
        if (key or structure_key(model)) != self.key:
            raise ValueError("BatchedModel: a model of another structure cannot join this device model")
        self._fill(j, model)
        self.timestep[j] = model.opt.timestep
        self.push(self.fields)
        self.device_model.opt.timestep.assign(self.timestep.astype(np.float32))

    def push(self, fields: Sequence[str]) -> None:
        """Send the host copies of ``fields`` to the device."""
        for f in fields:
            getattr(self.device_model, f).assign(self.host[f])
