"""The wrist sensor's pressing force written once (``plants.wrist``): a world's floats and the
lanes of many worlds give the same numbers, and the numbers are the closed form's."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fuzzy_foaic.plants.wrist import friction_along, pressing_force


def _worlds(n, seed):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(n, random_state=seed).as_matrix().reshape(n, 9)
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    return rng.normal(scale=30.0, size=(n, 3)), rng.normal(scale=9.0, size=(n, 3)), rng.uniform(0.2, 2.0, n), rot, normal


def test_the_pressing_force_on_lanes_equals_each_worlds_own_on_floats():
    force, accel, mass, rot, normal = _worlds(100, seed=5)
    lanes = pressing_force(force.T, accel.T, mass, rot.T, normal.T)
    for i in range(100):
        one = pressing_force(force[i].tolist(), accel[i].tolist(), float(mass[i]), rot[i].tolist(), normal[i].tolist())
        assert one == lanes[i]


def test_the_pressing_force_is_the_normal_component_of_the_rotated_reading_less_the_tools_inertia():
    force, accel, mass, rot, normal = _worlds(20, seed=6)
    for i in range(20):
        want = normal[i] @ (rot[i].reshape(3, 3) @ (force[i] - mass[i] * accel[i]))
        got = pressing_force(force[i].tolist(), accel[i].tolist(), float(mass[i]), rot[i].tolist(), normal[i].tolist())
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_the_frictions_share_along_the_normal_on_lanes_equals_each_worlds_own():
    rng = np.random.default_rng(8)
    forces, directions = rng.normal(size=(50, 4)), rng.normal(size=(50, 4, 3))
    normal = rng.normal(size=(50, 3))
    lanes = friction_along(forces.T, directions.transpose(1, 2, 0), normal.T)
    for i in range(50):
        one = friction_along(forces[i].tolist(), [tuple(d) for d in directions[i].tolist()], normal[i].tolist())
        assert one == lanes[i]
        assert one == pytest.approx(float(forces[i] @ (directions[i] @ normal[i])), rel=1e-12, abs=1e-12)
