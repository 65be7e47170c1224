"""The controller's Pinocchio models of a batch's worlds, and the calls on them over many worlds.

A batch's worlds each have a controller model (the computed torque's, the IK's and the force
feed-forward's: :attr:`Plant.pin_model <fuzzy_foaic.plants.base.Plant.pin_model>`), a copy of one
MJCF's model whose masses may be scaled (``plant.model_mass_scale``). :class:`ControllerModels` keeps

- one model and workspace per *kinematic structure* (models alike but for their inertias): the
  frame placements and Jacobians depend on nothing else, so the worlds of a structure share them;
- the distinct models (masses included), found by their inertias: where every world of a call has
  the same model, its ``rnea`` is one ``rneaInParallel`` call on that model's ``pin.ModelPool`` (a C++ loop over the worlds, on the
  calling thread), else world by world on the structure's workspace.

Every result is bit-identical to the per-world calls on each world's own model and data (a data
is a workspace: each call overwrites what it reads); ``tests/plants/test_controller_models.py``
checks it against the plain calls.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import tip_jacobian


def kinematic_twin(model: pin.Model) -> pin.Model:
    """A copy of ``model`` with every inertia zero: two models with equal twins have the same frame
    placements and Jacobians at every configuration."""
    twin = pin.Model(model)
    for i in range(twin.njoints):
        twin.inertias[i] = pin.Inertia.Zero()
    return twin


def _inertia_key(model: pin.Model) -> bytes:
    """Every body's inertial parameters and the gravity of ``model``, as bytes (a lookup key)."""
    parts = [model.inertias[i].toDynamicParameters() for i in range(model.njoints)]
    return np.concatenate([*parts, model.gravity.vector]).tobytes()


class ControllerModels:
    """The controller models of ``worlds`` worlds (module docstring); :meth:`load` gives world ``j`` its model."""

    def __init__(self, worlds: int) -> None:
        self.twins: list[pin.Model] = []
        self.kinematics: list[tuple[pin.Model, pin.Data]] = []
        """One model and workspace per kinematic structure."""
        self.distinct: list[pin.Model] = []
        self.pools: dict[int, pin.ModelPool] = {}
        """A ``pin.ModelPool`` of a distinct model, made when a call first runs on it alone."""
        self._by_key: dict[tuple, int] = {}
        self.models: list[pin.Model | None] = [None] * worlds
        self.kinematic_of = np.zeros(worlds, dtype=np.intp)
        self.model_of = np.zeros(worlds, dtype=np.intp)

    def load(self, j: int, model: pin.Model) -> None:
        """World ``j``'s controller model is ``model`` (its next run's)."""
        self.models[j] = model
        twin = kinematic_twin(model)
        for i, known in enumerate(self.twins):
            if known == twin:
                self.kinematic_of[j] = i
                break
        else:
            self.twins.append(twin)
            self.kinematics.append((model, model.createData()))
            self.kinematic_of[j] = len(self.twins) - 1
        self.model_of[j] = self._entry(model, int(self.kinematic_of[j]))
        self.one_model = len(self.distinct) == 1
        """Every world so far has one model (a call needs no look-up); set again by each :meth:`load`."""
        self.one_structure = len(self.twins) == 1

    def _entry(self, model: pin.Model, kinematic: int) -> int:
        """The index of ``model`` among the distinct models (a new entry if none is equal): looked
        up by its structure and inertias, then confirmed equal (one comparison)."""
        key = (kinematic, _inertia_key(model))
        i = self._by_key.get(key)
        if i is not None and (self.distinct[i] is model or self.distinct[i] == model):
            return i
        self.distinct.append(model)
        self._by_key[key] = len(self.distinct) - 1
        return len(self.distinct) - 1

    def rnea(self, listed: list[int] | np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``rnea`` (n, nv) of each world of ``listed`` on its model at the rows of ``q``, ``v``, ``a`` (n, nv)."""
        of = self.model_of[listed]
        if len(listed) and (self.one_model or of.min() == of.max()):
            out = np.empty((q.shape[1], q.shape[0]), order="F")  # columns: worlds (Pinocchio's batch layout)
            e = int(of[0])
            pool = self.pools.get(e)
            if pool is None:
                pool = self.pools[e] = pin.ModelPool(self.distinct[e], 1)
            pin.rneaInParallel(1, pool, q.T, v.T, a.T, out)
            return out.T
        tau = np.empty_like(a)
        rnea, models, kinematics, kin = pin.rnea, self.models, self.kinematics, self.kinematic_of
        structure = kin[listed].tolist()  # Python ints: the loop indexes lists with them
        for i, (j, e) in enumerate(zip(np.asarray(listed).tolist(), structure)):
            tau[i] = rnea(models[j], kinematics[e][1], q[i], v[i], a[i])
        return tau

    def structures(self, listed: list[int]) -> list[tuple[pin.Model, pin.Data, list[int]]]:
        """``[(model, data, positions)]``: the positions in ``listed`` of each kinematic structure's worlds."""
        if len(listed) == 0:
            return []
        of = self.kinematic_of[listed]
        if self.one_structure or of.min() == of.max():  # one structure (the common case): no grouping
            return [(*self.kinematics[int(of[0])], list(range(len(listed))))]
        return [(*self.kinematics[int(e)], np.nonzero(of == e)[0].tolist()) for e in np.unique(of)]

    def frame_kinematics(self, listed: list[int], q: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``frame_id``'s placement (n, 4, 4) [m, world] and ``LOCAL`` Jacobian (n, 6, nv) at ``q`` (n, nv)."""
        local = pin.LOCAL
        jacobians, placement, frame_jacobian = pin.computeJointJacobians, pin.updateFramePlacement, pin.getFrameJacobian
        poses, jacs = np.empty((len(listed), 4, 4)), np.empty((len(listed), 6, q.shape[1]))
        for model, data, positions in self.structures(listed):
            for i in positions:
                jacobians(model, data, q[i])  # also the forward kinematics
                poses[i] = placement(model, data, frame_id).homogeneous
                jacs[i] = frame_jacobian(model, data, frame_id, local).reshape(6, -1)  # (6,) where nv = 1
        return poses, jacs

    def tip_jacobians(self, listed: list[int], q: np.ndarray, frame_id: int) -> np.ndarray:
        """Frame ``frame_id``'s translational Jacobian (n, 3, nv) [world axes] at ``q`` (n, nv)
        (:func:`~fuzzy_foaic.plants.base.tip_jacobian`)."""
        out = np.empty((len(listed), 3, q.shape[1]))
        for model, data, positions in self.structures(listed):
            for i in positions:
                out[i] = tip_jacobian(model, data, frame_id, q[i])
        return out
