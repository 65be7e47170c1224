"""The Gymnasium environment and PolicyStrategy: Gymnasium's own checker for every action mode,
seeded determinism, bit-identical bench metrics through PolicyStrategy, vector envs, domain
randomisation from a study file, the admittances' set_gains against the closed form, and the
example learner improving on its start."""

import importlib.util
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import SAFETY_S
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import fuzzy_foaic
import fuzzy_foaic.gym  # noqa: F401  (registers fuzzy_foaic/Polishing-v0)
from fuzzy_foaic.bench.construct import build_strategy
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.bench.runner import plan, resolve_scenario, run_bench
from fuzzy_foaic.control.admittance import FractionalMassDamperSpring, IOAEffective, IOAParallel, MassDamperSpring
from fuzzy_foaic.control.fractional import GrunwaldLetnikov
from fuzzy_foaic.control.policy import OBSERVATION_NAMES, PolicyStrategy
from fuzzy_foaic.control.registry import StrategyError
from fuzzy_foaic.gym import ENV_ID, PolishingEnv
from fuzzy_foaic.scenario import ScenarioError, load_scenario
from fuzzy_foaic.testing import check_strategy

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"timing.duration_s": 1.0, "timing.contact_stage_s": 0.5}
TWO_S = {"timing.duration_s": 2.0}  # contact stage 0-1 s, tracking 1-2 s
MODES = ("offset", "residual", "gains")
TIMING_METRICS = ("wall_time_s", "real_time_factor")
IDX = {name: i for i, name in enumerate(OBSERVATION_NAMES)}


def _same_metrics(bench: dict, env: dict) -> None:
    """Every metric but the wall-clock ones equal, float for float (a missing value is NaN in info)."""
    assert set(bench) == set(env)
    for key, value in bench.items():
        if key in TIMING_METRICS:
            continue
        if value is None:
            assert math.isnan(env[key]), key
        else:
            assert env[key] == value, (key, env[key], value)


def _rollout(env, policy, seed=None):
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), infos, terminated, truncated


def _zero(env):
    return lambda obs: np.zeros(env.action_space.shape)


class BaseAsPolicy:
    """A built-in law as a policy in offset mode: its offset from the observed and desired force."""

    def __init__(self, name, scenario):
        self.law = build_strategy(name, scenario).strategy

    def reset(self):
        self.law.reset()

    def __call__(self, obs):
        return np.array([self.law.step(obs[IDX["f_obs"]], obs[IDX["f_d"]])])


# --------------------------------------------------------------------------- Gymnasium's checks


@pytest.mark.parametrize("mode", MODES)
def test_check_env_passes_for_every_action_mode(mode):
    env = gym.make(ENV_ID, action_mode=mode, **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings too
        check_env(env.unwrapped)
    assert env.observation_space.shape == (len(OBSERVATION_NAMES),)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    env.close()


def test_the_module_prefixed_id_makes_the_env_in_a_fresh_interpreter():
    code = (
        "import gymnasium, sys\n"
        "env = gymnasium.make('fuzzy_foaic.gym:fuzzy_foaic/Polishing-v0', scenario='onedof-constant',"
        " action_mode='residual', **{'timing.duration_s': 0.2, 'timing.contact_stage_s': 0.1})\n"
        "obs, info = env.reset(seed=0)\n"
        "print(type(env.unwrapped).__name__, env.unwrapped.scenario.name, env.unwrapped.scenario.timing.steps)\n"
        "assert 'fuzzy_foaic.gym' in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=SAFETY_S, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["PolishingEnv", "onedof-constant", "50"]


def test_episode_ends_truncated_at_the_duration_with_the_bench_metrics_in_info():
    env = PolishingEnv("onedof-constant", action_mode="residual", overrides=SHORT)
    obs, rewards, infos, terminated, truncated = _rollout(env, _zero(env), seed=0)
    assert truncated and not terminated
    assert len(rewards) == env.scenario.timing.steps + 1  # one step per control period, the last included
    assert "metrics" in infos[-1] and all("metrics" not in i for i in infos[:-1])
    assert infos[-1]["stable"] is True and infos[-1]["stop_reason"] is None
    assert np.all(obs >= env.observation_space.low) and np.all(obs <= env.observation_space.high)


# --------------------------------------------------------------------------- the reward


def test_reward_is_the_documented_cost_of_the_next_period_and_sums_from_the_bench_traces():
    """Recompute every step's reward from the bench's own traces of the same run (PolicyStrategy)."""
    sc = load_scenario(resolve_scenario("onedof-sine"), SHORT)
    env = PolishingEnv(sc, action_mode="residual", reward={"overshoot_weight": 3.0})
    _, rewards, _, _, _ = _rollout(env, _zero(env), seed=0)
    tr = run(RunSpec("p", "fuzzy-fo-aic", sc)).traces
    f_ref, t_c = sc.force.magnitude_n, sc.timing.contact_stage_s
    err = tr["f_e"][1:] - tr["f_d"][1:]
    cost = np.abs(err) / f_ref + 3.0 * np.where((tr["t"][1:] < t_c) & (err > 0), err, 0.0) / f_ref
    expected = -np.minimum(10.0, cost)
    np.testing.assert_allclose(rewards[:-1], expected, rtol=1e-12, atol=1e-15)
    assert rewards[-1] == 0.0  # the period that ends the run simulates nothing


def test_a_diverging_run_terminates_with_the_penalty_of_every_period_left():
    env = PolishingEnv("onedof-constant", action_mode="offset", overrides={**SHORT, "plant.force_limit_n": 30.0})
    push = lambda obs: np.array([env.action_bounds.offset_m])  # noqa: E731  (5 cm into a 4 kN/m surface)
    _, rewards, infos, terminated, truncated = _rollout(env, push, seed=0)
    assert terminated and not truncated
    k = len(rewards) - 1
    assert rewards[-1] == -10.0 * (env.scenario.timing.steps + 1 - k)
    assert infos[-1]["stable"] is False and infos[-1]["stop_reason"].startswith(("force_limit", "runaway"))
    assert infos[-1]["metrics"]["stable"] is False


# --------------------------------------------------------------------------- determinism


def test_seeded_episodes_are_deterministic_and_the_seed_drives_the_noise():
    def episode(seed, env=None):
        env = env or PolishingEnv("onedof-sine", action_mode="residual", overrides={**SHORT, "sensor.noise_std_n": 0.2})
        rng = np.random.default_rng(99)  # the same action sequence each time
        obs, rewards, _, _, _ = _rollout(env, lambda o: rng.uniform(-1e-3, 1e-3, size=1), seed=seed)
        return obs, rewards

    env = PolishingEnv("onedof-sine", action_mode="residual", overrides={**SHORT, "sensor.noise_std_n": 0.2})
    a, ra = episode(5, env)
    b, rb = episode(5, env)  # the same env again
    c, rc = episode(5)  # a fresh env
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    assert np.array_equal(a, c) and np.array_equal(ra, rc)
    d, _ = episode(6)
    assert not np.array_equal(a[:, IDX["f_obs"]], d[:, IDX["f_obs"]])
    # reset(seed = the scenario's seed) sees exactly the bench's noisy force samples
    sc = load_scenario(resolve_scenario("onedof-sine"), {**SHORT, "sensor.noise_std_n": 0.2})
    law = BaseAsPolicy("fuzzy-fo-aic", sc)
    law.reset()
    env = PolishingEnv(sc, action_mode="offset")
    obs, _, _, _, _ = _rollout(env, law, seed=sc.seed)
    assert np.array_equal(obs[:-1, IDX["f_obs"]], run(RunSpec("x", "fuzzy-fo-aic", sc)).traces["f_obs"])


# --------------------------------------------------------------------------- the bench, bit for bit


@pytest.fixture(scope="module")
def two_s():
    sc = load_scenario(resolve_scenario("onedof-sine"), TWO_S)
    return sc, {name: run(RunSpec(name, name, sc)).metrics for name in ("fuzzy-fo-aic", "io-ic")}


@pytest.mark.parametrize("mode", ["residual", "gains"])
def test_zero_residual_and_unit_gains_reproduce_the_base_metrics_exactly(two_s, mode):
    sc, bench = two_s
    env = PolishingEnv(sc, action_mode=mode, base="fuzzy-fo-aic")
    _, _, infos, _, truncated = _rollout(env, _zero(env), seed=0)
    assert truncated
    _same_metrics(bench["fuzzy-fo-aic"], infos[-1]["metrics"])


def test_the_base_law_as_an_offset_policy_reproduces_its_metrics_in_the_env_and_in_the_bench(
    two_s, tmp_path, monkeypatch
):
    sc, bench = two_s
    env = PolishingEnv(sc, action_mode="offset")
    law = BaseAsPolicy("fuzzy-fo-aic", sc)
    law.reset()
    _, _, infos, _, _ = _rollout(env, law, seed=0)
    _same_metrics(bench["fuzzy-fo-aic"], infos[-1]["metrics"])

    # the same, and a zero residual, through the bench as module:attr strategies (written records)
    (tmp_path / "gym_policies.py").write_text(
        "import numpy as np\n"
        "from fuzzy_foaic import PolicyStrategy\n"
        "from fuzzy_foaic.control.builtin_laws import build\n"
        "class Law:\n"
        "    def __init__(self):\n"
        "        self.law = build('fuzzy-fo-aic')\n"
        "    def reset(self):\n"
        "        self.law.reset()\n"
        "    def __call__(self, obs):\n"
        "        return [self.law.step(obs[0], obs[1])]\n"
        "LAW = PolicyStrategy(Law(), mode='offset', name='law-as-policy')\n"
        "ZERO = PolicyStrategy(lambda obs: [0.0], mode='residual', base='fuzzy-fo-aic', name='zero-residual')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "out").mkdir()
    records = run_bench(plan([sc], ["gym_policies:LAW", "gym_policies:ZERO"]), tmp_path / "out", jobs=1)
    assert [r["strategy"] for r in records] == ["law-as-policy", "zero-residual"]
    for r in records:
        _same_metrics(bench["fuzzy-fo-aic"], {k: (math.nan if v is None else v) for k, v in r["metrics"].items()})
    saved = json.loads((tmp_path / "out" / "results.json").read_text())["runs"]
    assert saved[1]["strategy_parameters"]["mode"] == "residual"
    assert saved[1]["strategy_parameters"]["base"] == "fuzzy-fo-aic"
    assert "u_base" in saved[1]["signals"]


def test_constant_gains_are_the_base_law_with_those_gains(two_s):
    """io-ic has no adaptive term: m_d, b_d scaled by s^a are the law built with the scaled gains."""
    sc, _ = two_s
    a = np.array([0.5, -0.25])
    s = 4.0  # ActionBounds.gain_scale_max
    s_m, s_b = math.exp(math.log(s) * a[0]), math.exp(math.log(s) * a[1])
    scaled = load_scenario(resolve_scenario("onedof-sine"), {**TWO_S, "strategy.impedance.mass": 1.0 * s_m,
                                                             "strategy.impedance.damping": 44.0 * s_b})  # fmt: skip
    env = PolishingEnv(sc, action_mode="gains", base="io-ic")
    _, _, infos, _, _ = _rollout(env, lambda obs: a, seed=0)
    _same_metrics(run(RunSpec("io-ic", "io-ic", scaled)).metrics, infos[-1]["metrics"])


@pytest.mark.parametrize("mode", MODES)
def test_policy_strategy_passes_the_strategy_conformance_check(mode):
    policy = (lambda obs: [0.004]) if mode == "offset" else (lambda obs: np.zeros(2 if mode == "gains" else 1))
    strategy = PolicyStrategy(policy, mode=mode, base=None if mode == "offset" else "fuzzy-io-aic")
    report = check_strategy(strategy, steps=100, closed_loop_s=0.5)
    assert report.closed_loop_stable


def test_policy_strategy_bad_input_is_one_clear_error():
    with pytest.raises(StrategyError, match="mode = 'bogus'"):
        PolicyStrategy(lambda o: [0.0], mode="bogus")
    with pytest.raises(StrategyError, match="needs a base strategy"):
        PolicyStrategy(lambda o: [0.0], mode="residual")
    with pytest.raises(StrategyError, match="set_gains"):
        PolicyStrategy(lambda o: [0.0, 0.0], mode="gains", base=PolicyStrategy(lambda o: [0.0]))
    strategy = PolicyStrategy(lambda o: [0.0, 1.0], mode="offset")
    with pytest.raises(StrategyError, match="expects 1 value"):
        strategy.step(0.0, 10.0)
    with pytest.raises(ValueError, match="action_mode = 'x'"):
        PolishingEnv(action_mode="x")
    with pytest.raises(TypeError, match="dotted keys"):
        PolishingEnv(duration=1.0)
    with pytest.raises(ScenarioError, match="timing.duration_s"):
        PolishingEnv(**{"timing.duration_s": -1.0})
    with pytest.raises(ValueError, match="cost_cap"):
        PolishingEnv(reward={"cost_cap": -1.0})


# --------------------------------------------------------------------------- vector envs


@pytest.mark.parametrize("vector", [SyncVectorEnv, AsyncVectorEnv])
def test_vector_envs_run_each_env_as_the_single_env_with_its_seed(vector):
    kw = {"scenario": "onedof-sine", "action_mode": "residual", "overrides": {**SHORT, "sensor.noise_std_n": 0.1}}
    venv = vector([lambda: PolishingEnv(**kw) for _ in range(2)])
    try:
        first, _ = venv.reset(seed=10)
        observations, rewards = [[first[i]] for i in range(2)], [[], []]
        done = np.zeros(2, dtype=bool)
        metrics = [None, None]
        while not done.all():
            obs, reward, terminated, truncated, info = venv.step(np.zeros((2, 1)))
            for i in np.nonzero(~done)[0]:
                observations[i].append(obs[i])
                rewards[i].append(reward[i])
                if terminated[i] or truncated[i]:
                    metrics[i] = info["metrics"]["rms_error_n"][i]
            done |= terminated | truncated
    finally:
        venv.close()
    for i in range(2):  # the vector env seeds env i with seed + i
        single_obs, single_rewards, infos, _, _ = _rollout(PolishingEnv(**kw), lambda o: np.zeros(1), seed=10 + i)
        assert np.array_equal(np.array(observations[i]), single_obs)
        assert np.array_equal(np.array(rewards[i]), single_rewards)
        assert metrics[i] == infos[-1]["metrics"]["rms_error_n"]
    assert rewards[0] != rewards[1]  # different noise


# --------------------------------------------------------------------------- domain randomisation


def test_randomize_draws_the_study_distributions_from_the_seed(tmp_path):
    study = tmp_path / "rand.toml"
    study.write_text(
        "[scenario]\n"
        f'extends = "{(ROOT / "scenarios" / "onedof-sine.toml").as_posix()}"\n'
        'name = "rand"\n'
        "[timing]\nduration_s = 0.2\ncontact_stage_s = 0.1\n"
        '[study]\nsamples = 4\nsampler = "random"\n'
        "[study.vary]\n"
        '"surface.stiffness_n_per_m" = { loguniform = [2000.0, 8000.0] }\n'
        '"force.profile" = { choice = ["constant", "sine"] }\n'
    )
    env = gym.make(ENV_ID, randomize=str(study), action_mode="residual").unwrapped
    seen = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        u = np.random.default_rng(seed).random(2)  # Gymnasium's generator for that seed
        k0 = math.exp(math.log(2000.0) + u[0] * (math.log(8000.0) - math.log(2000.0)))
        profile = ["constant", "sine"][int(u[1] * 2)]
        assert info["conditions"] == {"surface.stiffness_n_per_m": k0, "force.profile": profile}
        sc = env.episode.scenario
        assert sc.surface.stiffness_n_per_m == k0 and sc.force.profile == profile and sc.seed == seed
        seen.add(profile)
    assert seen == {"constant", "sine"}
    a = _rollout(env, _zero(env), seed=3)[0]
    env.reset(seed=4)
    assert np.array_equal(a, _rollout(env, _zero(env), seed=3)[0])
    with pytest.raises(ValueError, match="give one"):
        PolishingEnv("onedof-sine", randomize=str(study))


# --------------------------------------------------------------------------- variable impedance: set_gains


def _closed_form(m, b, w, T, v0, steps):
    """Backward-difference ``m u'' + b u' = w`` at constant ``w``, velocity ``v_k = (u_k - u_k-1) / T``:
    ``v_k - w/b = r (v_k-1 - w/b)``, ``r = m / (m + b T)``, from ``v0``; the next ``steps`` values."""
    r = m / (m + b * T)
    return w / b + (v0 - w / b) * r ** np.arange(1, steps + 1)


@pytest.mark.parametrize("kind", ["io", "effective", "parallel", "gl2"])
def test_set_gains_switches_the_law_to_the_closed_form_of_the_new_gains(kind):
    T, w, beta, n = 0.004, 3.0, 0.7, 200
    m1, b1, m2, b2 = 1.0, 44.0, 3.0, 20.0
    make = {
        "io": lambda: MassDamperSpring(m1, b1, 0.0, T),
        "effective": lambda: IOAEffective(m1, b1, 0.0, beta, T),
        "parallel": lambda: IOAParallel(m1, b1, 0.0, beta, T),
        "gl2": lambda: FractionalMassDamperSpring(GrunwaldLetnikov(2.0, T, 3), m1, b1, 0.0),  # D^2 exactly
    }[kind]
    adm = make()
    assert adm.gains == (m1, b1)
    u = [adm.step(w) for _ in range(n)]
    adm.set_gains(m2, b2)  # mid-run: the history is kept
    assert adm.gains == (m2, b2)
    u += [adm.step(w) for _ in range(n)]
    v = np.diff(np.concatenate([[0.0], u])) / T
    if kind == "parallel":  # beta IO + (1 - beta) damper, whose velocity is w / b at once
        io1 = _closed_form(m1, b1, w, T, 0.0, n)
        io2 = _closed_form(m2, b2, w, T, io1[-1], n)
        expected = np.concatenate([beta * io1 + (1 - beta) * w / b1, beta * io2 + (1 - beta) * w / b2])
    else:
        scale = (1 / beta, 1 / (beta * (1 - beta))) if kind == "effective" else (1.0, 1.0)  # eq. (9)
        v1 = _closed_form(m1 * scale[0], b1 * scale[1], w, T, 0.0, n)
        expected = np.concatenate([v1, _closed_form(m2 * scale[0], b2 * scale[1], w, T, v1[-1], n)])
    np.testing.assert_allclose(v, expected, rtol=1e-10)
    assert adm.rho_gain == pytest.approx(b2 / (beta * (1 - beta)) if kind == "effective" else b2, rel=1e-15)
    adm.set_gains(m1, b1)  # back to the constructor's gains: the same coefficients, bit for bit
    adm.reset()
    fresh = make()
    assert [adm.step(w) for _ in range(50)] == [fresh.step(w) for _ in range(50)]
    with pytest.raises(ValueError, match="damping"):
        adm.set_gains(1.0, 0.0)


# --------------------------------------------------------------------------- the example learner


def test_the_example_learner_beats_its_start(monkeypatch):
    spec = importlib.util.spec_from_file_location("random_search_policy", ROOT / "examples" / "random_search_policy.py")
    example = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "random_search_policy", example)
    spec.loader.exec_module(example)
    env = example.training_env("onedof-sine", duration_s=1.0)
    result = example.train(env, iterations=5, directions=3, seed=0)
    assert result.episodes == 1 + 5 * 7
    assert result.final_return > result.start_return
    policy = example.LinearResidualPolicy(result.theta, 10.0, env.action_bounds.residual_m)
    assert example.episode_return(env, policy) == result.final_return  # deterministic
    # the start is Fuzzy-FO-AIC itself; the learned policy, as a strategy, runs in the bench
    strategy = example.learned_strategy(policy)
    assert isinstance(strategy, fuzzy_foaic.PolicyStrategy)
    sc = env.scenario
    learned = run_with(strategy, sc)
    base = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc))
    env_metrics = _rollout(env, policy, seed=0)[2][-1]["metrics"]
    _same_metrics(learned.metrics, env_metrics)
    assert learned.metrics["rms_error_n"] != base.metrics["rms_error_n"]


def run_with(factory, scenario):
    """A bench run of a strategy object (what ``--strategy module:attr`` resolves to)."""
    from fuzzy_foaic.bench.loop import Episode
    from fuzzy_foaic.control.interface import signals_of

    strategy = factory(scenario.timing.period_s, contact_stage_s=scenario.timing.contact_stage_s)
    strategy.reset()
    episode = Episode(scenario)
    while not episode.done:
        obs = episode.observe()
        episode.step(strategy.step(obs.f_obs, obs.f_d), signals_of(strategy))
    return episode.result(RunSpec("learned", "learned", scenario))
