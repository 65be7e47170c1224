"""``fuzzy_foaic/Polishing-v0`` as a native vector environment: many worlds in lockstep.

:class:`PolishingVectorEnv` is ``num_envs`` copies of :class:`~fuzzy_foaic.gym.env.PolishingEnv`
stepped together on the batched engine (:class:`~fuzzy_foaic.bench.batch.Lockstep`, ``docs/batch.md``):
one :meth:`step` is one control period of every world, its physics and inner loop as array
operations over the worlds. Each world is the single environment exactly: the same observation,
action modes and bounds, reward, seeding and episode ends, so world ``i`` reset with seed ``s + i``
gives, action for action, what ``PolishingEnv`` reset with ``s + i`` gives, bit for bit (a test).

Autoreset (Gymnasium's ``NEXT_STEP``): the step after a world's episode ended resets that world
(its action ignored, reward 0, neither terminated nor truncated; its next episode drawn from its
own generator). ``info`` holds arrays, one entry per world: ``t``, ``f_e``, ``f_d``, ``x``, ``u``
(as the single environment's), ``seed`` (the episode's noise seed); at an episode's end
``stop_reason`` and ``stable`` (with their ``_stop_reason`` / ``_stable`` masks) and the run's
metrics under ``metrics`` (a dict of arrays, NaN where not ended; mask ``_metrics``);
:attr:`last_results` keeps each world's last finished run.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..bench.batch import Lockstep, check_backend
from ..bench.metrics import METRIC_NAMES
from ..bench.records import RunResult, RunSpec
from ..control.policy import ActionBounds, ObservationBounds
from ..scenario import Scenario
from .env import PolishingEnv, RewardParams, draw_scenario, make_controller, period_cost


class PolishingVectorEnv(VectorEnv):
    """``num_envs`` polishing worlds in lockstep (module docstring); ``backend`` their physics
    (``mujoco``; ``warp``, ``warp:cpu``, ``warp:cuda``: MuJoCo Warp, ``docs/warp.md``); the other
    arguments are :class:`~fuzzy_foaic.gym.env.PolishingEnv`'s, the same for every world."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        scenario: str | Path | Scenario | None = None,
        action_mode: str = "offset",
        base: str | None = None,
        randomize: str | Path | None = None,
        reward: RewardParams | Mapping[str, Any] | None = None,
        action_bounds: ActionBounds | Mapping[str, Any] | None = None,
        observation_bounds: ObservationBounds | Mapping[str, Any] | None = None,
        overrides: Mapping[str, Any] | None = None,
        backend: str = "mujoco",
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= 1024:
            raise ValueError(f"num_envs = {num_envs!r} is out of range: allowed integers in [1, 1024]")
        # one single environment validates the arguments and holds what every world shares
        self.template = PolishingEnv(
            scenario, action_mode, base, randomize, reward, action_bounds, observation_bounds, overrides, **kwargs
        )
        t = self.template
        self.num_envs = num_envs
        self.single_observation_space = t.observation_space
        self.single_action_space = t.action_space
        self.observation_space = batch_space(t.observation_space, num_envs)
        self.action_space = batch_space(t.action_space, num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._scenarios: list[Scenario] = [t.scenario] * num_envs
        self._controllers: list = [None] * num_envs
        self._scales = np.zeros(num_envs)
        self._lockstep: Lockstep | None = None
        self._ended = np.zeros(num_envs, dtype=bool)
        """Worlds whose episode ended at the last step (reset by the next one)."""
        self.backend = check_backend(backend)
        """The physics (``mujoco``, ``warp:cpu``, ``warp:cuda``: ``docs/warp.md``)."""
        self.conditions: list[dict[str, Any]] = [{} for _ in range(num_envs)]
        """With ``randomize``: world ``i``'s drawn values of its current episode (varied key -> value;
        ``info["conditions"]`` of the step that began it)."""
        self.last_results: list[RunResult | None] = [None] * num_envs

    # ----------------------------------------------------------------- worlds

    def _new_episode(self, i: int, seed: int | None) -> RunSpec:
        """World ``i``'s next episode: its scenario drawn (as ``PolishingEnv.reset``), its controller."""
        t = self.template
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        sc, self.conditions[i] = draw_scenario(t.scenario, t.study, self._rngs[i], seed)
        self._scenarios[i] = sc
        ctl = make_controller(t.action_mode, t.base_name, sc, t.action_bounds, t.observation_bounds)
        ctl.reset()
        self._controllers[i] = ctl
        self._scales[i] = t.reward_params.force_scale_n or sc.force.magnitude_n
        return RunSpec(ctl.name, ctl.name, sc)

    def _observe(self, worlds: np.ndarray) -> tuple[np.ndarray, dict]:
        """Observe ``worlds`` at their periods: the policy observations and the per-step info."""
        ls = self._lockstep
        t, f_obs, f_e, x, _ = ls.observe(worlds)
        obs = np.array([self._controllers[i].observe(float(a), float(b))
                        for i, a, b in zip(worlds.tolist(), f_obs.tolist(), ls.f_d[worlds].tolist())])  # fmt: skip
        return obs, {"t": t, "f_e": f_e, "f_d": ls.f_d[worlds].copy(), "x": x}

    # ----------------------------------------------------------------- Gymnasium API

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every world (``seed``: an int gives world ``i`` the seed ``seed + i``; a list, one
        each). ``options = {"reset_mask": mask}`` resets only the worlds where ``mask`` holds."""
        n = self.num_envs
        seeds = [seed + i for i in range(n)] if isinstance(seed, int) else list(seed or [None] * n)
        if len(seeds) != n:
            raise ValueError(f"seed: {len(seeds)} seeds for {n} worlds")
        mask = np.ones(n, dtype=bool) if not options or "reset_mask" not in options else np.asarray(options["reset_mask"], dtype=bool)
        if self._lockstep is None and not mask.all():
            raise ValueError("reset_mask: the first reset resets every world")
        worlds = np.nonzero(mask)[0]
        specs = {int(i): self._new_episode(int(i), seeds[i]) for i in worlds}
        if self._lockstep is None:
            self._lockstep = Lockstep([specs[i] for i in range(n)], traces=True, strategies=False, backend=self.backend)
        else:
            for i, spec in specs.items():
                self._lockstep.restart(i, spec)
        self._ended[worlds] = False
        obs, info = self._observe(worlds)
        out = np.zeros((n, *self.single_observation_space.shape))
        out[worlds] = obs
        full = {key: _spread(value, worlds, n) for key, value in info.items()}
        full["u"] = np.zeros(n)
        full["seed"] = np.array([s.seed for s in self._scenarios])
        self._add_conditions(full, worlds)
        return out, full

    def _add_conditions(self, info: dict, worlds: np.ndarray) -> None:
        """``info["conditions"]`` of the worlds that began an episode, as the single env's reset
        gives it, stacked as Gymnasium's vector envs stack a dict (arrays and ``_key`` masks)."""
        for i in worlds.tolist():
            if self.conditions[i]:
                self._add_info(info, {"conditions": dict(self.conditions[i])}, int(i))

    def step(self, actions):
        ls = self._lockstep
        if ls is None:
            raise RuntimeError("reset() the environment first")
        n = self.num_envs
        actions = np.asarray(actions, dtype=float)
        restart = np.nonzero(self._ended)[0]
        for i in restart:  # autoreset: the worlds that ended last step start their next episode
            ls.restart(int(i), self._new_episode(int(i), None))
        self._ended[restart] = False
        going = np.array([i for i in range(n) if i not in set(restart.tolist())], dtype=np.intp)
        obs = np.zeros((n, *self.single_observation_space.shape))
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        info: dict[str, Any] = {"u": np.zeros(n), "t": np.zeros(n), "f_e": np.zeros(n), "f_d": np.zeros(n), "x": np.zeros(n)}
        if restart.size:
            first, first_info = self._observe(restart)
            obs[restart] = first
            for key, value in first_info.items():
                info[key][restart] = value
        if going.size:
            self._step_worlds(going, actions, obs, reward, terminated, truncated, info)
        info["seed"] = np.array([s.seed for s in self._scenarios])
        self._add_conditions(info, restart)
        return obs, reward, terminated, truncated, info

    def _step_worlds(self, going, actions, obs, reward, terminated, truncated, info) -> None:
        """One period of the worlds ``going`` (``PolishingEnv.step`` for each)."""
        ls = self._lockstep
        k = ls.k[going].copy()
        u = np.array([self._controllers[i].act(np.asarray(actions[i], dtype=float)) for i in going.tolist()])
        for i in going.tolist():
            signals = self._controllers[i].signals()
            if signals:
                ls.record_signals(i, signals)
        ls.act(going, u, ls.f_e[going], ls.x[going], ls.k_e[going])
        info["u"][going] = u
        ended = ls.done[going]
        nxt = going[~ended]
        if nxt.size:
            nobs, ninfo = self._observe(nxt)
            obs[nxt] = nobs
            for key, value in ninfo.items():
                info[key][nxt] = value
            for i, fe, fd, t in zip(nxt.tolist(), ninfo["f_e"].tolist(), ninfo["f_d"].tolist(), ninfo["t"].tolist()):
                reward[i] = -period_cost(self.template.reward_params, float(self._scales[i]), self._scenarios[i], fe, fd, t)
        done = going[ended]
        if done.size:
            self._finish(done, k[ended], obs, reward, terminated, truncated, info)

    def _finish(self, done, k, obs, reward, terminated, truncated, info) -> None:
        """The worlds whose episode ended this step: the last period's info, the reward, the results."""
        ls, n = self._lockstep, self.num_envs
        info["stop_reason"] = np.full(n, None, dtype=object)
        info["_stop_reason"] = np.zeros(n, dtype=bool)
        info["stable"] = np.zeros(n, dtype=bool)
        info["_stable"] = np.zeros(n, dtype=bool)
        info["metrics"] = {m: np.full(n, math.nan) for m in METRIC_NAMES}
        info["_metrics"] = np.zeros(n, dtype=bool)
        for i, ki in zip(done.tolist(), k.tolist()):
            ctl = self._controllers[i]
            last = dict(zip(ls.columns, ls.table[i, ki].tolist()))
            for key in ("t", "f_e", "f_d", "x"):
                info[key][i] = last[key]
            obs[i] = ctl.builder.observe(last["f_obs"], last["f_d"])
            if ls.stable[i]:
                truncated[i] = True
            else:
                reward[i] = -self.template.reward_params.cost_cap * (int(ls.steps[i]) - ki)
                terminated[i] = True
            result = ls.result(i, ctl.name, dataclasses.asdict(ctl.params))
            self.last_results[i] = result
            for m, v in result.metrics.items():
                if m in info["metrics"]:
                    info["metrics"][m][i] = math.nan if v is None else float(v)
            info["stop_reason"][i] = ls.reasons[i]
            info["stable"][i] = bool(ls.stable[i])
            info["_stop_reason"][i] = info["_stable"][i] = info["_metrics"][i] = True
        self._ended[done] = True


def _spread(values: np.ndarray, worlds: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[worlds] = values
    return out


__all__ = ["PolishingVectorEnv"]
