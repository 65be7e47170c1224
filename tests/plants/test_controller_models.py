"""The controller models of many worlds (``plants.controller_models``): one shared workspace per
kinematic structure and one ``rneaInParallel`` call where the worlds share a model give, bit for
bit, what each world's own model and data give through the plain Pinocchio calls."""

import numpy as np
import pinocchio as pin
import pytest

from fuzzy_foaic.assets import models_dir
from fuzzy_foaic.plants.base import tip_jacobian
from fuzzy_foaic.plants.controller_models import ControllerModels, kinematic_twin
from fuzzy_foaic.plants.models import scaled_pinocchio_model

MODELS = ["puma560.xml", "onedof.xml"]


def _worlds(name, scales):
    path = models_dir() / name
    return [scaled_pinocchio_model(path, s) for s in scales]


def _states(model, n, seed):
    rng = np.random.default_rng(seed)
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) for _ in range(n)])
    return q, rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv))


def _group(models):
    group = ControllerModels(len(models))
    for j, m in enumerate(models):
        group.load(j, m)
    return group


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("scales", [[1.0] * 5, [0.8, 1.0, 0.93, 0.8, 0.87]], ids=["one-model", "scaled-masses"])
def test_rnea_over_worlds_equals_each_worlds_own_call(name, scales):
    models = _worlds(name, scales)
    q, v, a = _states(models[0], len(models), seed=1)
    listed = [3, 0, 4, 1, 2]  # any order of the worlds
    got = _group(models).rnea(listed, q, v, a)
    want = np.array([pin.rnea(models[j], models[j].createData(), q[i], v[i], a[i]) for i, j in enumerate(listed)])
    np.testing.assert_array_equal(got, want)
    assert got.shape == (len(listed), models[0].nv)


@pytest.mark.parametrize("name", MODELS)
def test_frame_kinematics_on_a_shared_workspace_equal_each_worlds_own(name):
    models = _worlds(name, [0.8, 1.0, 0.91, 0.8])
    fid = models[0].nframes - 1
    q, _, _ = _states(models[0], len(models), seed=2)
    group = _group(models)
    assert len(group.kinematics) == 1  # masses differ, the structure does not
    poses, jacs = group.frame_kinematics([0, 1, 2, 3], q, fid)
    tips = group.tip_jacobians([0, 1, 2, 3], q, fid)
    for j, model in enumerate(models):
        data = model.createData()
        pin.computeJointJacobians(model, data, q[j])
        np.testing.assert_array_equal(poses[j], pin.updateFramePlacement(model, data, fid).homogeneous)
        np.testing.assert_array_equal(jacs[j], pin.getFrameJacobian(model, data, fid, pin.LOCAL).reshape(6, -1))
        np.testing.assert_array_equal(tips[j], tip_jacobian(model, model.createData(), fid, q[j]))


def test_worlds_of_two_structures_each_get_their_own_kinematics():
    puma = scaled_pinocchio_model(models_dir() / "puma560.xml", 1.0)
    bent = pin.Model(puma)
    bent.jointPlacements[2] = pin.SE3(np.eye(3), np.array([0.0, 0.05, 0.0])) * bent.jointPlacements[2]
    models = [puma, bent, puma, bent]
    group = _group(models)
    assert len(group.kinematics) == 2
    fid = puma.nframes - 1
    q, v, a = _states(puma, 4, seed=3)
    poses, _ = group.frame_kinematics([0, 1, 2, 3], q, fid)
    tau = group.rnea([0, 1, 2, 3], q, v, a)
    for j, model in enumerate(models):
        data = model.createData()
        pin.framesForwardKinematics(model, data, q[j])
        np.testing.assert_array_equal(poses[j], data.oMf[fid].homogeneous)
        np.testing.assert_array_equal(tau[j], pin.rnea(model, model.createData(), q[j], v[j], a[j]))
    assert not np.array_equal(poses[0], poses[1])  # the twins tell the structures apart


def test_kinematic_twin_ignores_masses_only():
    puma = scaled_pinocchio_model(models_dir() / "puma560.xml", 1.0)
    light = scaled_pinocchio_model(models_dir() / "puma560.xml", 0.8)
    assert puma != light
    assert kinematic_twin(puma) == kinematic_twin(light)
    moved = pin.Model(puma)
    moved.jointPlacements[1] = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.01])) * moved.jointPlacements[1]
    assert kinematic_twin(moved) != kinematic_twin(puma)
