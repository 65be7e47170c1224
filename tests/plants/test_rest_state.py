"""A batch's plants compute their rest state in their scene's shared model copy and data
(``Plant.shares_data``): each keeps the rest state and model values its own copy would give, and
the compiled scene itself is never edited."""

from pathlib import Path

import numpy as np

from fuzzy_foaic.plants.factory import make_plant
from fuzzy_foaic.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _variants():
    base = SCENARIOS / "puma560-constant.toml"
    return [
        load_scenario(base, {"plant.coulomb_friction_scale": 0.5, "timing.physics_dt_s": 0.0005}),
        load_scenario(base, {"surface.stiffness_n_per_m": 9000.0, "surface.friction": 0.3}),
        load_scenario(base, {"plant.start_offset_m": 0.004, "plant.model_mass_scale": 0.8}),
    ]


def _same(a, b):
    assert np.array_equal(a.state, b.state)
    assert a.fields.keys() == b.fields.keys()
    for name, value in a.fields.items():
        assert np.array_equal(value, b.fields[name]), name
    assert (a.contact_force_n, a.observed_force_n) == (b.contact_force_n, b.observed_force_n)
    assert np.array_equal(a.tip_velocity, b.tip_velocity)


def test_plants_sharing_their_scenes_workspace_keep_the_rest_state_their_own_copy_gives():
    scenarios = _variants()
    shared = [make_plant(sc, shared_data=True) for sc in scenarios]  # one after the other, as a batch builds them
    assert all(p.shares_data for p in shared)
    for sc, plant in zip(scenarios, shared):
        own = make_plant(sc)
        assert not own.shares_data
        _same(plant.rest, own.rest)


def test_the_compiled_scene_is_never_edited_by_the_plants_made_from_it():
    scenarios = _variants()
    first = make_plant(scenarios[0])
    scene = first.compiled_scene
    before = {name: np.array(value, copy=True) for name, value in first.rest.fields.items() if name != "opt.timestep"}
    before = {name: np.array(getattr(scene, name), copy=True) for name in before}
    timestep = scene.opt.timestep
    for sc in scenarios:
        make_plant(sc, shared_data=True)
        make_plant(sc)
    assert scene.opt.timestep == timestep
    for name, value in before.items():
        assert np.array_equal(getattr(scene, name), value), name


def test_a_plant_that_reads_its_own_data_each_period_never_shares_it():
    sc = load_scenario(SCENARIOS / "puma560-cylinder-constant.toml")
    plant = make_plant(sc, shared_data=True)
    assert plant.reads_own_data and not plant.shares_data
