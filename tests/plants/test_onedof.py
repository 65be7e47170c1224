"""The 1-DOF plant: contact stiffness in N/m, the wrist sensor, MuJoCo vs Pinocchio."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from dynamics_check import assert_same_dynamics

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.plants import OneDofPlant, model_path
from fuzzy_foaic.scenario import load_scenario

SCENARIOS = scenarios_dir()

SCENARIO = SCENARIOS / "onedof-constant.toml"


def _push(plant, force_n, duration_s):
    """Drive the slider with a constant joint force (no controller); sample every control period."""
    samples = []
    d = plant.data
    for _ in range(int(round(duration_s / plant.period_s))):
        d.ctrl[:] = force_n
        plant.advance()
        pen = -min((d.contact[i].dist for i in range(d.ncon)), default=0.0)
        samples.append((plant.time_s, plant.contact_force(), pen, plant.tip_normal_position(), plant.observed_force()))
    return np.array(samples)


def test_effective_stiffness_follows_k_e_of_t():
    # Steady contact under a constant 15 N push while k_e(t) = 4000 + 800 sin(pi t / 2)
    # varies: contact force / penetration must be k_e(t) in N/m.
    sc = load_scenario(SCENARIO)
    plant = OneDofPlant(sc)
    s = _push(plant, 15.0, 6.0)
    t, f, pen, tip = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
    steady = t > 1.0
    # the stiffness in force at the step that produced it: the solref was set at the step's start
    k_expected = np.array([sc.surface.stiffness(ti - sc.timing.physics_dt_s) for ti in t])
    ratio = f[steady] / pen[steady]
    assert np.max(np.abs(ratio / k_expected[steady] - 1.0)) < 0.005
    # the tip site measures the same penetration as MuJoCo's contact
    np.testing.assert_allclose(tip[steady], pen[steady], rtol=1e-6)
    # and the stiffness really moved over the run (the check is not on a constant)
    assert np.ptp(ratio) > 1000.0


def test_contact_force_sensor_is_mujocos_constraint_force():
    """The plant reads the contact force from its touch sensor: each period it is, bit for bit, the
    sum of MuJoCo's constraint forces of the contacts with the surface geom (one row each), and the
    tip's velocity sensor is ``mj_objectVelocity``'s."""
    plant = OneDofPlant(load_scenario(SCENARIO))
    d, m = plant.data, plant.model
    geom, tip = plant.surface.geom_id, m.site("tool_tip").id
    va = plant.surface.velocity_adr
    vel, touching = np.zeros(6), 0
    for k in range(400):
        d.ctrl[:] = 15.0 * np.sin(0.02 * k)  # in and out of contact
        plant.advance()
        efc = sum(d.efc_force[c.efc_address] for c in d.contact if geom in (c.geom1, c.geom2))
        assert plant.contact_force() == efc
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, tip, vel, 0)
        assert np.array_equal(d.sensordata[va : va + 3], vel[3:])
        touching += d.ncon > 0
    assert 50 < touching < 350  # both in and out of contact


def test_wrist_sensor_gives_the_contact_force():
    plant = OneDofPlant(load_scenario(SCENARIO))
    s = _push(plant, 12.0, 3.0)
    f, f_obs = s[:, 1], s[:, 4]
    steady = s[:, 0] > 1.0
    np.testing.assert_allclose(f_obs[steady], f[steady], rtol=0.01)


def test_pinocchio_and_mujoco_agree_on_the_same_mjcf():
    path = model_path("onedof.xml")
    assert_same_dynamics(path, path, states=20, seed=0, sites=("tool_tip", "ft_sensor"))
    pm = pin.buildModelFromMJCF(str(path))
    assert pin.crba(pm, pm.createData(), np.zeros(1))[0, 0] == pytest.approx(1.0)  # m_r = 1 kg


def test_model_mass_scale_is_the_papers_0_8_kg():
    plant = OneDofPlant(load_scenario(SCENARIO))
    assert pin.crba(plant.pin_model, plant.pin_data, np.zeros(1))[0, 0] == pytest.approx(0.8)


def test_friction_is_eq_43():
    m = mujoco.MjModel.from_xml_path(str(model_path("onedof.xml")))
    j = m.joint("slide")
    assert m.dof_damping[j.dofadr[0]] == pytest.approx(1.2)
    assert m.dof_frictionloss[j.dofadr[0]] == pytest.approx(4.0)


def test_a_run_raises_no_mujoco_warning():
    from fuzzy_foaic.bench.loop import run
    from fuzzy_foaic.bench.records import RunSpec

    sc = load_scenario(SCENARIO, {"timing.duration_s": 1.5})
    r = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc))
    assert r.warnings == {}
    assert r.metrics["stable"]
