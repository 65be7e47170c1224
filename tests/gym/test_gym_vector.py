"""The native vector environment: world i of PolishingVectorEnv is PolishingEnv reset with seed s + i,
action for action, bit for bit (observations, rewards, episode ends, infos, metrics), through the
autoreset into its next episode; registration with ``gymnasium.make_vec``; partial resets."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

from fuzzy_foaic.gym import ENV_ID, PolishingEnv, PolishingVectorEnv

SHORT = {"timing__duration_s": 0.5, "timing__contact_stage_s": 0.25, "sensor__noise_std_n": 0.1}


def _same_conditions(info: dict, i: int, single: dict) -> None:
    """The single env's reset info ``conditions`` (with ``randomize``) in world ``i`` of the vector info."""
    if "conditions" not in single:
        assert not info.get("_conditions", np.zeros(i + 1, dtype=bool))[i]
        return
    assert info["_conditions"][i]
    mine = {k: v[i] for k, v in info["conditions"].items() if not k.startswith("_")}
    assert mine == single["conditions"] and all(info["conditions"][f"_{k}"][i] for k in mine)


def _compare(venv: PolishingVectorEnv, singles: list[PolishingEnv], seed: int, episodes: int = 2) -> None:
    n = venv.num_envs
    obs, info = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        o1, i1 = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], o1)
        assert info["seed"][i] == i1["seed"] and info["f_e"][i] == i1["f_e"]
        _same_conditions(info, i, i1)
    rng = np.random.default_rng(seed)
    finished = np.zeros(n, dtype=int)
    pending = np.zeros(n, dtype=bool)  # the single env's reset is due (the vector env resets by itself)
    for _ in range(2000):
        if finished.min() >= episodes:
            return
        actions = rng.uniform(-1.0, 1.0, size=(n, *venv.single_action_space.shape)) * 0.2
        obs, reward, terminated, truncated, info = venv.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:  # the autoreset step: the next episode's first observation
                o1, i1 = env.reset()
                assert np.array_equal(obs[i], o1) and reward[i] == 0.0 and not terminated[i] and not truncated[i]
                assert info["seed"][i] == i1["seed"]
                _same_conditions(info, i, i1)
                pending[i] = False
                continue
            o1, r1, te1, tr1, i1 = env.step(actions[i])
            assert np.array_equal(obs[i], o1) and reward[i] == r1 and terminated[i] == te1 and truncated[i] == tr1
            for key in ("t", "f_e", "f_d", "x", "u"):
                assert info[key][i] == i1[key], key
            if te1 or tr1:
                assert info["_metrics"][i] and info["stop_reason"][i] == i1["stop_reason"]
                for name, value in i1["metrics"].items():
                    if name not in ("wall_time_s", "real_time_factor"):
                        mine = info["metrics"][name][i]
                        assert mine == value or (math.isnan(mine) and math.isnan(value)), name
                finished[i] += 1
                pending[i] = True
    raise AssertionError("the episodes did not end")


@pytest.mark.parametrize(
    ("scenario", "mode"), [("onedof-sine", "offset"), ("puma560-sine", "residual"), ("onedof-constant", "gains")]
)
def test_each_world_is_the_single_environment(scenario, mode):
    kwargs = {"scenario": scenario, "action_mode": mode, **SHORT}
    venv = PolishingVectorEnv(3, **kwargs)
    _compare(venv, [PolishingEnv(**kwargs) for _ in range(3)], seed=7)


def test_randomised_worlds_draw_their_own_conditions():
    kwargs = {"randomize": "onedof-paper-choices", **SHORT}
    venv = PolishingVectorEnv(2, **kwargs)
    _compare(venv, [PolishingEnv(**kwargs) for _ in range(2)], seed=3, episodes=2)  # through an autoreset
    assert venv.conditions[0] != venv.conditions[1]


def test_make_vec_builds_the_native_vector_env():
    import fuzzy_foaic.gym  # noqa: F401  (registers the ids)

    envs = gymnasium.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", scenario="onedof-sine",
                              **SHORT)  # fmt: skip
    base = envs.unwrapped if hasattr(envs, "unwrapped") else envs
    assert isinstance(base, PolishingVectorEnv) and envs.num_envs == 4
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, *envs.single_observation_space.shape)
    obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert obs.shape[0] == reward.shape[0] == terminated.shape[0] == truncated.shape[0] == 4
    envs.close()


def test_a_partial_reset_restarts_only_the_masked_worlds():
    venv = PolishingVectorEnv(3, scenario="onedof-sine", **SHORT)
    venv.reset(seed=1)
    for _ in range(5):
        venv.step(np.zeros((3, *venv.single_action_space.shape)))
    obs, info = venv.reset(seed=[None, 11, None], options={"reset_mask": np.array([False, True, False])})
    assert list(venv._lockstep.k) == [5, 0, 5] and info["t"][1] == 0.0
    single = PolishingEnv(scenario="onedof-sine", **SHORT)
    o1, _ = single.reset(seed=11)
    assert np.array_equal(obs[1], o1)


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="num_envs"):
        PolishingVectorEnv(0)
    with pytest.raises(ValueError, match="num_envs"):
        PolishingVectorEnv(True)
