"""The polishing friction (fuzzy_foaic.plants.friction) against closed forms.

A 1 kg block on three slide joints (x: the normal; y and a third axis in the y-z
plane, oblique so that MuJoCo's mass matrix and damping derivative have off-diagonal
terms, as an arm's do), the friction actuators at its tip site, no gravity, ``mu = 0.3``, ``f_n = 10 N``:
the Coulomb force is ``mu f_n = 3 N`` and the stick damper ``c = mu f_n / v_eps =
3000 N s/m``. At ``h = 1 ms``, ``c h / m = 3``: an explicit damper would diverge
(``v_{k+1} = (1 - c h / m) v_k = -2 v_k``); MuJoCo's implicitfast integrator gives
``v_{k+1} = v_k / (1 + c h / m)``. A clamped (slipping) actuator is a constant
force, integrated exactly by the semi-implicit Euler step.
"""

import math

import mujoco
import numpy as np
import pytest

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.bench.construct import build_strategy
from fuzzy_foaic.bench.loop import Episode
from fuzzy_foaic.plants import OneDofPlant
from fuzzy_foaic.plants.friction import (
    ACTUATORS,
    OCTAGON_BOUND,
    SHARE,
    SMOOTHING_M_S,
    TipFriction,
    add_tip_friction,
    aim_and_scale,
)
from fuzzy_foaic.scenario import ScenarioError, load_scenario

MU, F_N, MASS, H = 0.3, 10.0, 1.0, 1e-3
LIMIT = MU * F_N
C = LIMIT / SMOOTHING_M_S
NORMAL = (1.0, 0.0, 0.0)
JOINT = "slide"  # the 1-DOF model's joint
AXES = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.6, 0.8]])
"""The slide joints' axes (rows): the block's velocity is ``AXES.T @ qvel``."""

BLOCK = f"""
<mujoco>
  <option timestep="{H}" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="block">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="w" type="slide" axis="{' '.join(map(str, AXES[2]))}"/>
      <geom type="sphere" size="0.01" mass="{MASS}" contype="0" conaffinity="0"/>
      <site name="tip" pos="0.01 0 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def block(velocity):
    spec = mujoco.MjSpec.from_string(BLOCK)
    add_tip_friction(spec, "tip")
    site = mujoco.mjtObj.mjOBJ_SITE  # the tip's velocity, as the plants' scenes carry it
    spec.add_sensor(name="tip_velocity", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=site, objname="tip")
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qvel[:] = np.linalg.solve(AXES.T, velocity)
    mujoco.mj_forward(model, data)
    velocity_adr = int(model.sensor_adr[model.sensor("tip_velocity").id])
    return model, data, TipFriction(model, data, "tip", MU, velocity_adr)


def velocity(data):
    """The block's velocity (3,) [m/s], world frame."""
    return AXES.T @ data.qvel


def steps(model, data, friction, n, f_n=F_N, per_update=1):
    for _ in range(n // per_update):
        friction.update(f_n, NORMAL)
        mujoco.mj_step(model, data, per_update)


def test_slip_decelerates_at_mu_f_n_over_m_along_the_velocity():
    v0 = 0.1
    direction = np.array([math.cos(0.5), math.sin(0.5)])
    model, data, friction = block([0.05, *(v0 * direction)])  # a normal velocity too: ignored
    steps(model, data, friction, 20, per_update=4)  # re-aimed once per 4 ms period, as the plant does
    expected = (v0 - 20 * H * LIMIT / MASS) * direction
    np.testing.assert_allclose(velocity(data)[1:], expected, rtol=0, atol=1e-12)
    assert velocity(data)[0] == pytest.approx(0.05, abs=1e-15)  # no friction along the normal
    np.testing.assert_allclose(friction.force_world(), [0.0, *(-LIMIT * direction)], rtol=0, atol=1e-12)


def test_stick_damper_is_implicit_where_an_explicit_one_would_diverge():
    v0 = 0.2 * SMOOTHING_M_S  # c v0 = 0.6 N < mu f_n: the damper, not the limit
    model, data, friction = block([0.0, v0, 0.0])
    for k in range(1, 6):
        steps(model, data, friction, 1)
        assert velocity(data)[1] == pytest.approx(v0 / (1.0 + C * H / MASS) ** k, rel=1e-9)


def test_a_force_below_the_limit_creeps_at_f_over_c_and_above_it_slips():
    model, data, friction = block([0.0, 0.0, 0.0])
    data.xfrc_applied[model.body("block").id, 1] = 2.0  # N along y: 2 N < 3 N
    steps(model, data, friction, 60)
    assert velocity(data)[1] == pytest.approx(2.0 / C, rel=1e-9)  # fixed point of (m v + h F) / (m + h c)
    data.xfrc_applied[model.body("block").id, 1] = 4.0  # above mu f_n: slips
    steps(model, data, friction, 20)  # reaches the limit within a few steps
    v = velocity(data)[1]
    steps(model, data, friction, 10)
    assert velocity(data)[1] - v == pytest.approx(10 * H * (4.0 - LIMIT) / MASS, rel=1e-9)


def test_the_stick_damper_is_isotropic_and_implicit_in_every_direction():
    """Aimed at rest, a small velocity in any tangent direction meets the damper ``-c v`` (the
    four dampers' sum is ``c I`` in the tangent plane, none at its limit), and implicitfast takes
    all of it implicitly: ``v_k = v_0 / (1 + c h / m)^k`` at ``c h / m = 3``, where an explicit
    damper would diverge. (Off ``t_1`` this needs the across and diagonal dampers' derivatives.)"""
    for theta in np.linspace(0.0, math.pi, 13):
        model, data, friction = block([0.0, 0.0, 0.0])
        friction.update(F_N, NORMAL)  # aimed at rest, then held: the dampers are linear here
        v0 = 0.2 * SMOOTHING_M_S * np.array([0.0, math.cos(theta), math.sin(theta)])
        data.qvel[:] = np.linalg.solve(AXES.T, v0)
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(friction.force_world(), -C * v0, rtol=0, atol=1e-12)
        for k in range(1, 6):
            mujoco.mj_step(model, data)
            np.testing.assert_allclose(velocity(data), v0 / (1.0 + C * H / MASS) ** k, rtol=0, atol=1e-15)


def test_sliding_off_the_aimed_direction_stays_within_the_octagon():
    """The dampers are aimed once per period: a tip sliding at an angle to that direction meets
    the sum of the clipped dampers. Its component against the motion is at least ``mu f_n``, its
    magnitude at most the octagon's circumradius ``mu f_n / cos(pi / 8)``, which it reaches at the
    vertices (every 45 degrees from 22.5; two orthogonal clipped dampers would give up to
    ``sqrt(2) mu f_n``); along the aimed direction it is ``mu f_n``."""
    speed = 0.05
    model, data, friction = block([0.0, speed, 0.0])
    friction.update(F_N, NORMAL)
    magnitudes = []
    for theta in np.linspace(0.0, 2.0 * math.pi, 721):
        v_hat = np.array([0.0, math.cos(theta), math.sin(theta)])
        data.qvel[:] = np.linalg.solve(AXES.T, speed * v_hat)
        mujoco.mj_forward(model, data)
        force = friction.force_world()
        assert force[0] == pytest.approx(0.0, abs=1e-12)  # in the tangent plane
        magnitudes.append(np.linalg.norm(force))
        assert force @ v_hat <= -LIMIT * (1.0 - 1e-12)  # against the motion: at least mu f_n
        if theta == 0.0:
            np.testing.assert_allclose(force, [0.0, -LIMIT, 0.0], rtol=0, atol=1e-12)
    assert min(magnitudes) >= LIMIT * (1.0 - 1e-12)
    assert max(magnitudes) == pytest.approx(OCTAGON_BOUND * LIMIT, rel=1e-9)  # a vertex, on the grid


def test_no_normal_force_no_friction():
    model, data, friction = block([0.0, 0.1, 0.0])
    steps(model, data, friction, 10, f_n=0.0)
    assert velocity(data)[1] == pytest.approx(0.1, abs=1e-15)


def test_the_arm_slides_with_the_coulomb_force_of_each_period():
    """PUMA 560 strokes: every period each friction actuator stays within its share of mu times the
    period's normal force and their sum within the octagon's bound; in the tracking stage the tip
    slides at ~5 cm/s, so the friction along the sliding direction is mu f_n."""
    scenario = load_scenario(scenarios_dir() / "puma560-constant.toml", {"timing.duration_s": 2.0})
    mu = scenario.surface.friction
    strategy = build_strategy("io-aic", scenario).strategy
    strategy.reset()
    episode = Episode(scenario)
    plant = episode.plant
    checked = 0
    while not episode.done:
        obs = episode.observe()
        episode.step(strategy.step(obs.f_obs, obs.f_d))
        if episode.done:
            break
        mu_fn = mu * max(obs.f_e, 0.0)
        per_axis = plant.data.actuator_force[-len(ACTUATORS) :]
        assert np.all(np.abs(per_axis) <= SHARE * mu_fn * (1.0 + 1e-12))
        assert np.linalg.norm(plant._friction.force_world()) <= OCTAGON_BOUND * mu_fn * (1.0 + 1e-12)
        if obs.t > 1.2:  # sliding (the stroke starts at 1 s)
            force = plant._friction.force_world()
            assert force @ plant._friction.sliding_direction == pytest.approx(-mu * obs.f_e, rel=1e-9)
            checked += 1
    assert checked > 150


def test_the_wrist_reading_and_motion_equal_a_real_force_at_the_tip():
    """Independent reference: the same friction force applied by MuJoCo as an external force on
    the tool at the tip (``xfrc_applied``, which the wrist sensor does see) gives the same joint
    accelerations as the actuators, and the raw sensor then reads what the plant's wrist reading
    (MuJoCo's sensor plus the friction added back) reads with the actuators."""
    scenario = load_scenario(scenarios_dir() / "puma560-constant.toml", {"timing.duration_s": 1.5})
    strategy = build_strategy("io-aic", scenario).strategy
    strategy.reset()
    episode = Episode(scenario)
    plant = episode.plant
    while episode.k < 330:  # sliding, t = 1.32 s
        obs = episode.observe()
        episode.step(strategy.step(obs.f_obs, obs.f_d))
    model, data = plant.model, plant.data
    mujoco.mj_forward(model, data)
    force = plant._friction.force_world()
    assert np.linalg.norm(force) > 1.0  # sliding: about mu f_n
    wrist, qacc = plant.wrist_force_world(), data.qacc.copy()

    other = mujoco.MjData(model)
    mujoco.mj_setState(model, other, _state(model, data), mujoco.mjtState.mjSTATE_INTEGRATION)
    rows = slice(model.nu - len(ACTUATORS), model.nu)
    ranges = model.actuator_forcerange[rows].copy()
    model.actuator_forcerange[rows] = 0.0  # the actuators off ...
    tool = model.body(plant.tool_body).id
    mujoco.mj_kinematics(model, other)
    lever = other.site_xpos[plant._tip_id] - other.xipos[tool]
    other.xfrc_applied[tool] = np.concatenate([force, np.cross(lever, force)])  # ... the same force on the tool
    mujoco.mj_forward(model, other)
    model.actuator_forcerange[rows] = ranges
    raw = other.site_xmat[plant._site_id].reshape(3, 3) @ other.sensordata[plant._force_adr : plant._force_adr + 3]
    np.testing.assert_allclose(other.qacc, qacc, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(raw, wrist, rtol=0, atol=1e-9)


def _state(model, data):
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    return state


def test_a_model_with_other_actuators_before_or_after_the_motors_is_refused():
    """The plant writes the motors' torques to ``ctrl[:nv]`` and the friction's actuators are the
    last four: a model with another actuator is refused with a one-line error, not misdriven."""

    class ExtraActuator(OneDofPlant):
        def _load_model(self, mj_file):
            spec = mujoco.MjSpec.from_file(str(mj_file))
            spec.add_actuator(name="extra", target=JOINT, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            self._add_instruments(spec)  # the contact sensors every plant's scene carries
            return spec.compile()

    with pytest.raises(ScenarioError, match="first 1 actuators must be the joint motors, in dof order"):
        ExtraActuator(load_scenario(scenarios_dir() / "onedof-constant.toml"))


def test_the_aim_and_scale_of_a_stack_is_each_worlds_alone_and_the_laws():
    """``aim_and_scale`` over 200 worlds: each world's numbers are its own alone (a stack of one, the
    single run's call) bit for bit, and they are the law's: ``t_1`` the tangential velocity's
    direction (any unit tangent at rest), ``t_2 = n x t_1``, the diagonals between, ``L = mu f_n /
    (1 + sqrt 2)``, dampers ``L / v_eps``, ``sqrt 2 L / v_eps`` and ``mu f_n / sqrt(|v_t|^2 +
    ((1 + sqrt 2) v_eps)^2)``."""
    rng = np.random.default_rng(11)
    n = 200
    normal = rng.normal(size=(n, 3))
    normal[:40] = [0.95, 0.1, 0.0]  # |n_x| >= 0.9: the other tangent at rest
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    velocity = rng.normal(scale=0.01, size=(n, 3))
    velocity[::5] = 0.0  # at rest
    velocity[1::5] = 3.0 * normal[1::5]  # along the normal only: no tangential speed
    mu_fn = rng.uniform(0.1, 20.0, size=n)
    gear, damping, limit = np.empty((n, 4, 3)), np.empty((n, 4)), np.empty(n)
    aim_and_scale(velocity, normal, mu_fn, gear, damping, limit)
    for i in range(n):
        g1, c1, l1 = np.empty((1, 4, 3)), np.empty((1, 4)), np.empty(1)
        aim_and_scale(velocity[i : i + 1], normal[i : i + 1], mu_fn[i : i + 1], g1, c1, l1)
        assert np.array_equal(g1[0], gear[i]) and np.array_equal(c1[0], damping[i]) and l1[0] == limit[i]
        t1, t2 = gear[i, 0], gear[i, 2]
        assert abs(t1 @ normal[i]) < 1e-12 and abs(t1 @ t1 - 1.0) < 1e-12
        np.testing.assert_allclose(t2, np.cross(normal[i], t1), atol=1e-12)
        np.testing.assert_allclose(gear[i, 1], (t1 + t2) / math.sqrt(2.0), atol=1e-12)
        np.testing.assert_allclose(gear[i, 3], (t2 - t1) / math.sqrt(2.0), atol=1e-12)
        v_t = velocity[i] - (velocity[i] @ normal[i]) * normal[i]
        speed = np.linalg.norm(v_t)
        if speed > 1e-9:
            np.testing.assert_allclose(t1, v_t / speed, atol=1e-12)
        lim = mu_fn[i] / (1.0 + math.sqrt(2.0))
        assert limit[i] == pytest.approx(lim, rel=1e-15)
        across = mu_fn[i] / math.sqrt(speed**2 + (SMOOTHING_M_S * (1.0 + math.sqrt(2.0))) ** 2)
        np.testing.assert_allclose(-damping[i], [lim / SMOOTHING_M_S, math.sqrt(2.0) * lim / SMOOTHING_M_S,
                                                 across, math.sqrt(2.0) * lim / SMOOTHING_M_S], rtol=1e-12)  # fmt: skip
