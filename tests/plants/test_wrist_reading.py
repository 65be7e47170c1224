"""The wrist sensor's pressing force written once (``plants.wrist.wrist_readings``): a world alone
(a stack of one, the single run's call) and in a stack give the same numbers, and the numbers are
the closed form's."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fuzzy_foaic.plants.wrist import wrist_readings

FORCE_ADR, ACCEL_ADR = 2, 7  # where the readings sit in a world's sensor data


def _worlds(n, seed):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(n, random_state=seed).as_matrix().reshape(n, 9)
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    sensordata = rng.normal(size=(n, 12))
    sensordata[:, FORCE_ADR : FORCE_ADR + 3] *= 30.0
    sensordata[:, ACCEL_ADR : ACCEL_ADR + 3] *= 9.0
    friction = rng.uniform(size=n) < 0.5
    forces, directions = rng.normal(size=(n, 4)), rng.normal(size=(n, 4, 3))
    return sensordata, rng.uniform(0.2, 2.0, n), rot, normal, friction, forces, directions


def _readings(sensordata, mass, rot, normal, friction, forces, directions):
    out = np.empty(len(mass))
    wrist_readings(sensordata, FORCE_ADR, ACCEL_ADR, mass, rot, normal, friction, forces, directions, out)
    return out


def test_a_worlds_wrist_reading_alone_is_its_reading_in_a_stack():
    worlds = _worlds(100, seed=5)
    stack = _readings(*worlds)
    for i in range(100):
        assert _readings(*(a[i : i + 1] for a in worlds))[0] == stack[i]


def test_the_pressing_force_is_the_normal_component_of_the_rotated_reading_less_the_tools_inertia_and_friction():
    sensordata, mass, rot, normal, friction, forces, directions = _worlds(40, seed=6)
    got = _readings(sensordata, mass, rot, normal, friction, forces, directions)
    for i in range(40):
        force, accel = sensordata[i, FORCE_ADR : FORCE_ADR + 3], sensordata[i, ACCEL_ADR : ACCEL_ADR + 3]
        want = normal[i] @ (rot[i].reshape(3, 3) @ (force - mass[i] * accel))
        if friction[i]:  # the dampers' forces along their directions, seen along n
            want -= forces[i] @ (directions[i] @ normal[i])
        assert got[i] == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert friction.any() and not friction.all()
