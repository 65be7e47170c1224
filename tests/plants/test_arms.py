"""UR5 and Panda from example-robot-data: the loader, one description for both simulators,
the polishing scene."""

import importlib.metadata

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from dynamics_check import assert_same_dynamics

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.plants import make_plant
from fuzzy_foaic.plants.robots import ARMS, robots_dir, scene_file, urdf_for_mujoco
from fuzzy_foaic.scenario import ScenarioError, load_scenario

SCENARIOS = scenarios_dir()

NAMES = list(ARMS)


def test_urdfs_are_found_through_the_installed_package():
    dist = importlib.metadata.distribution("example-robot-data")
    root = robots_dir()
    assert str(root).startswith(str(dist.locate_file("")))
    for arm in ARMS.values():
        assert (root / arm.urdf).is_file()


@pytest.mark.parametrize("name", NAMES)
def test_package_uris_resolved_and_visual_meshes_dropped(name):
    text = urdf_for_mujoco(ARMS[name])
    assert "package://" not in text
    assert "<visual" not in text  # DAE visuals: MuJoCo cannot read them
    assert ".stl" in text.lower()  # the collision meshes stand in


def _models(name):
    path = str(scene_file(name))
    m = mujoco.MjModel.from_xml_path(path)
    return m, mujoco.MjData(m), pin.buildModelFromMJCF(path)


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_equals_mujoco_at_random_states(name):
    # the fixed base: no free joint in either; the same sites in the same places
    path = scene_file(name)
    m, pm = assert_same_dynamics(path, path, states=50, seed=1, sites=("tool_tip", "ft_sensor", "tool_com"))
    assert pm.nv == m.nv == len(ARMS[name].home)


def test_panda_fingers_are_removed():
    m, _, _ = _models("panda")
    names = {m.body(i).name for i in range(m.nbody)}
    assert not {"panda_leftfinger", "panda_rightfinger"} & names
    assert m.nq == 7


@pytest.mark.parametrize("name", NAMES)
def test_scene_runs_one_second_without_warnings(name):
    m, d, _ = _models(name)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    for _ in range(int(round(1.0 / m.opt.timestep))):
        d.ctrl[:] = d.qfrc_bias
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)


@pytest.mark.parametrize("name", NAMES)
def test_surface_stiffness_while_polishing(name):
    sc = load_scenario(SCENARIOS / f"{name}-constant.toml")
    plant = make_plant(sc)
    d = plant.data
    rows = []
    for _ in range(int(round(3.0 / plant.period_s))):
        plant.command(0.004)
        plant.advance()
        if d.ncon:
            pen = -min(d.contact[i].dist for i in range(d.ncon))
            k = sc.surface.stiffness(plant.time_s - sc.timing.physics_dt_s)
            rows.append((plant.time_s, plant.contact_force(), pen, k, plant.observed_force()))
    r = np.array(rows)
    steady = r[:, 0] > 1.5
    assert steady.sum() > 100
    assert np.max(np.abs(r[steady, 1] / r[steady, 2] / r[steady, 3] - 1.0)) < 0.01
    np.testing.assert_allclose(r[steady, 4], r[steady, 1], rtol=0.02)


@pytest.mark.parametrize("name", NAMES)
def test_strategies_run_on_the_arm(name):
    sc = load_scenario(SCENARIOS / f"{name}-sine.toml", {"timing.duration_s": 1.5})
    for strategy in ("io-ic", "fuzzy-fo-aic"):
        r = run(RunSpec(strategy, strategy, sc))
        assert r.metrics["stable"] and r.warnings == {}
        assert r.metrics["contact_time_s"] is not None


def test_unknown_arm_lists_the_known_ones(tmp_path):
    with pytest.raises(ScenarioError, match="puma560.*ur5.*panda"):
        load_scenario(SCENARIOS / "ur5-constant.toml", {"plant.model": "kuka"})


@pytest.mark.parametrize("name", ["puma560-sine", "ur5-constant"])
def test_plants_of_one_scene_share_its_compilation_but_never_their_models(name):
    """The scene is compiled once per process and copied for each plant (as the Pinocchio model is
    parsed once and copied): a copy is the compiled model, field for field, and what one plant
    writes into its models (the surface solref each period, its own mass scale) reaches no other."""
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    a, b = make_plant(sc), make_plant(sc)
    assert a.model is not b.model and a.pin_model is not b.pin_model
    fresh = mujoco.MjSpec.from_file(str(a.model_files(sc)[0]))
    a._add_instruments(fresh)
    fresh = fresh.compile()
    fresh.opt.timestep = sc.timing.physics_dt_s
    for field in ("body_mass", "body_inertia", "geom_size", "geom_pos", "jnt_range", "dof_armature", "dof_damping"):
        assert np.array_equal(getattr(a.model, field), getattr(fresh, field)), field
    nv = a.model.nv  # the friction actuators' gears are the plant's to aim (it writes them at reset)
    assert np.array_equal(a.model.actuator_gear[:nv], fresh.actuator_gear[:nv])
    g = a.surface.geom_id
    before = b.model.geom_solref[g].copy()
    a.surface.set(1234.0)
    assert np.array_equal(b.model.geom_solref[g], before) and not np.array_equal(a.model.geom_solref[g], before)
    heavy = make_plant(load_scenario(SCENARIOS / f"{name}.toml", {"plant.model_mass_scale": 1.3}))
    masses = [p.pin_model.inertias[1].mass for p in (a, b, heavy)]
    assert masses[0] == masses[1] and masses[2] == pytest.approx(masses[0] * 1.3 / sc.plant.model_mass_scale, rel=1e-12)
