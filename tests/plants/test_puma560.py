"""The PUMA 560 model: one MJCF for MuJoCo and Pinocchio, the toolbox's golden gravity, the
polishing scene's contact stiffness and wrist sensor."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from dynamics_check import assert_same_dynamics

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.plants import ArmPlant, model_path
from fuzzy_foaic.scenario import load_scenario

SCENARIOS = scenarios_dir()

ARM = str(model_path("puma560.xml"))
SCENE = str(model_path("polishing_scene.xml"))
QN = np.array([0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, 0.0])  # the toolbox's nominal pose
# robotics-toolbox-python tests/test_DHRobot.py::test_rne at qn, zero velocity and acceleration
GOLDEN_GRAVITY = np.array([-0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0.0])


def test_pinocchio_equals_mujoco_at_random_states():
    m, pm = assert_same_dynamics(ARM, ARM, states=100, seed=0, sites=("tool_tip", "ft_sensor", "tool_com"))
    assert [pm.names[i] for i in range(1, pm.njoints)] == [m.joint(i).name for i in range(m.njnt)]


def _arm_without_tool(tmp_path):
    spec = mujoco.MjSpec.from_file(ARM)
    spec.delete(spec.body("tool"))
    path = tmp_path / "puma560_bare.xml"
    path.write_text(spec.to_xml())
    return path


def test_gravity_at_qn_is_the_toolbox_golden_value(tmp_path):
    # The golden value is for the bare arm; the frame mapping is the identity
    # (world = DH base frame, q = DH joint angles, no offsets).
    bare = _arm_without_tool(tmp_path)
    m = mujoco.MjModel.from_xml_path(str(bare))
    d = mujoco.MjData(m)
    d.qpos[:] = QN
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qfrc_bias, GOLDEN_GRAVITY, atol=1e-2)
    pm = pin.buildModelFromMJCF(str(bare))
    np.testing.assert_allclose(pin.computeGeneralizedGravity(pm, pm.createData(), QN), GOLDEN_GRAVITY, atol=1e-2)


def test_named_poses_and_limits():
    m = mujoco.MjModel.from_xml_path(ARM)
    np.testing.assert_allclose(np.degrees(m.jnt_range[:, 1]), [160, 225, 45, 170, 100, 266], atol=1e-6)
    np.testing.assert_allclose(m.key("qn").qpos, QN, atol=1e-8)
    np.testing.assert_allclose(m.dof_armature, [0.784, 2.325, 0.577, 0.191, 0.171, 0.194])
    np.testing.assert_allclose(m.dof_damping, [5.80, 9.50, 3.98, 0.41, 0.43, 0.22])


def test_scene_runs_one_second_without_warnings():
    m = mujoco.MjModel.from_xml_path(SCENE)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    for _ in range(int(round(1.0 / m.opt.timestep))):
        d.ctrl[:] = d.qfrc_bias  # hold against gravity
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.isfinite(d.qpos).all()


def _polish(scenario, push_m=0.004, seconds=4.0):
    """Hold the tool 4 mm beyond the surface while the path runs; sample the contact."""
    plant = ArmPlant(scenario)
    d = plant.data
    rows = []
    for _ in range(int(round(seconds / plant.period_s))):
        plant.command(push_m)
        plant.advance()
        if d.ncon:
            pen = -min(d.contact[i].dist for i in range(d.ncon))
            k = scenario.surface.stiffness(plant.time_s - scenario.timing.physics_dt_s)
            rows.append((plant.time_s, plant.contact_force(), pen, k, plant.observed_force()))
    return plant, np.array(rows)


@pytest.fixture(scope="module")
def polishing():
    sc = load_scenario(SCENARIOS / "puma560-constant.toml")
    return sc, *_polish(sc)


def test_surface_stiffness_follows_k_e_of_t_while_polishing(polishing):
    sc, plant, rows = polishing
    t, f, pen, k = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    steady = t > 1.5  # the stroke runs from 1 s on
    assert np.max(np.abs(f[steady] / pen[steady] / k[steady] - 1.0)) < 0.01
    assert np.ptp(k[steady]) > 1000.0


def test_wrist_sensor_agrees_with_the_contact_force(polishing):
    sc, plant, rows = polishing
    steady = rows[:, 0] > 1.5
    np.testing.assert_allclose(rows[steady, 4], rows[steady, 1], rtol=0.02)


def test_polishing_friction_acts_along_the_stroke(polishing):
    sc, plant, rows = polishing
    # The tool moves along +y; Coulomb friction mu f_n opposes it, so the arm (the
    # sensor's parent) drags the tool with +mu f_n along y. (MuJoCo's own sensor misses the
    # friction, applied by actuators through the joints: the plant's reading adds it back.)
    f_sensor_world = plant.wrist_force_world()
    f_n = rows[-1, 1]
    assert f_sensor_world[1] == pytest.approx(sc.surface.friction * f_n, rel=0.05)


def test_all_strategies_run_on_the_puma():
    sc = load_scenario(SCENARIOS / "puma560-constant.toml", {"timing.duration_s": 1.5, "timing.contact_stage_s": 1.0})
    for name in ("io-ic", "io-aic", "fuzzy-fo-aic"):
        r = run(RunSpec(name, name, sc))
        assert r.metrics["stable"], name
        assert r.warnings == {}, name
        assert r.metrics["contact_time_s"] < 0.5
