"""The polishing task as a Gymnasium environment: one step is one control period ``T``.

Built on :class:`fuzzy_foaic.bench.loop.Episode` (the bench's own loop) and the
control layer's :class:`~fuzzy_foaic.control.policy.PolicyStrategy`: the
observation, the action modes and their bounds are those of
:mod:`fuzzy_foaic.control.policy`, computed by the same code, so a policy
trained here runs bit for bit the same as a strategy in the bench.

Reward of the step that applies the action of period ``k`` (the transition to
period ``k + 1``), with ``F = reward.force_scale_n`` (default: the scenario's
``force.magnitude_n``) and the TRUE contact force ``f_e`` of period ``k + 1``:

    r_k = -min(cost_cap, |f_e - f_d| / F + overshoot_weight * max(0, f_e - f_d) / F * [t < t_c])

The step that ends the run (the last period: nothing is simulated after it)
earns 0 and returns ``truncated = True`` (the run's duration is a time limit).
A run that stops unstable (divergence, non-finite state, a force beyond
``plant.force_limit_n``, or any other stop the bench reports) ends with
``terminated = True`` and ``r = -cost_cap * (periods left, this one included)``:
the worst reward of every period not run, so that diverging never pays.

``info`` of every step: ``t`` [s], ``f_e`` [N] (true), ``f_d`` [N], ``x`` [m] (the
true tip position along the normal from the true surface, > 0 penetrating) of the
new period (on the step that ends the run: of its last period) and ``u`` [m] (the
offset applied); the final observation repeats the last period's forces. At the episode's end also
``metrics`` (the bench's metrics of the run, a missing value given as NaN),
``stop_reason`` (``None`` for a run that reached its end) and ``stable``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..assets import scenarios_dir
from ..bench.construct import build_strategy, check_strategy_tables
from ..bench.loop import Episode
from ..bench.records import RunResult, RunSpec
from ..bench.runner import resolve_scenario
from ..control.params import Validated, build_params, param
from ..control.policy import (
    ACTION_MODES,
    ActionBounds,
    ObservationBounds,
    PolicyStrategy,
    action_space_bounds,
)
from ..control.registry import StrategyError
from ..scenario import Scenario, ScenarioError, load_scenario, with_override

DEFAULT_SCENARIO = "onedof-sine"
DEFAULT_BASE = "fuzzy-fo-aic"
SEED_MODULUS = 2**32


@dataclass(frozen=True)
class RewardParams(Validated):
    """Weights of the reward (see the module docstring)."""

    overshoot_weight: float = param(
        1.0, low=0.0, high=1e3, low_open=False, doc="weight of the overshoot max(0, f_e - f_d) / F in the contact stage"
    )
    cost_cap: float = param(
        10.0, low=0.0, high=1e6, doc="largest cost of one period (and the divergence penalty per period left)"
    )
    force_scale_n: float = param(
        0.0,
        unit="N",
        low=0.0,
        high=1e6,
        low_open=False,
        doc="F, the force the errors are divided by; 0: the scenario's force.magnitude_n",
    )


def _as_params(cls: type, value: Any, name: str) -> Any:
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        return build_params(cls, value, name)
    raise ValueError(f"{name} = {value!r}: expected a {cls.__name__} or a table of its fields")


def _overrides_of(overrides: Mapping[str, Any] | None, kwargs: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(overrides or {})
    for key, value in kwargs.items():
        dotted = key.replace("__", ".")
        if "." not in dotted:
            raise TypeError(
                f"PolishingEnv: unknown argument {key!r}; scenario overrides are dotted keys such as "
                "timing.duration_s (or timing__duration_s)"
            )
        out[dotted] = value
    return out


def _study_path(name: str | Path) -> Path:
    p = Path(name)
    if p.exists():
        return p
    stem = p.name[:-5] if p.name.endswith(".toml") else p.name
    candidate = scenarios_dir() / "studies" / f"{stem}.toml"
    return candidate if candidate.is_file() else p


class PolishingEnv(gym.Env):
    """``fuzzy_foaic/Polishing-v0``: force tracking on a compliant surface, one control period per step.

    Args:
        scenario: a scenario name (``onedof-sine``, ``puma560-sine``, ...), a TOML file,
            or a :class:`~fuzzy_foaic.scenario.Scenario`; default ``onedof-sine``
            (or, with ``randomize``, the study file's own scenario).
        action_mode: ``offset``, ``residual`` or ``gains`` (:mod:`fuzzy_foaic.control.policy`).
        base: the base strategy of ``residual`` and ``gains`` (default ``fuzzy-fo-aic``),
            built by the bench from the scenario (its ``[strategy.*]`` tables).
        randomize: a study file (``[study.vary]``, :mod:`fuzzy_foaic.study`): each reset
            draws the varied keys from their distributions with the env's generator.
        reward: :class:`RewardParams` or a table of its fields.
        action_bounds: :class:`~fuzzy_foaic.control.policy.ActionBounds` or a table.
        observation_bounds: :class:`~fuzzy_foaic.control.policy.ObservationBounds` or a table.
        overrides: dotted scenario keys -> values, as ``--set``.
        **kwargs: more overrides, as keyword arguments: ``**{"timing.duration_s": 1.0}``
            or ``timing__duration_s=1.0``.

    Seeding: ``reset(seed=s)`` seeds the env's generator; the run's sensor noise uses
    the scenario seed ``s mod 2^32`` (so ``seed = scenario.seed`` gives the bench's
    noise) and the randomised keys are drawn from the generator; a reset without a
    seed draws the noise seed from the generator too. Same seed, same episode.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario | None = None,
        action_mode: str = "offset",
        base: str | None = None,
        randomize: str | Path | None = None,
        reward: RewardParams | Mapping[str, Any] | None = None,
        action_bounds: ActionBounds | Mapping[str, Any] | None = None,
        observation_bounds: ObservationBounds | Mapping[str, Any] | None = None,
        overrides: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode = {action_mode!r} is not allowed: choose one of {', '.join(ACTION_MODES)}")
        if render_mode is not None:
            raise ValueError(
                f"render_mode = {render_mode!r}: this environment does not render (record runs with the bench)"
            )
        self.render_mode = None
        self.action_mode = action_mode
        self.base_name = base or DEFAULT_BASE
        self.reward_params = _as_params(RewardParams, reward, "reward")
        self.action_bounds = _as_params(ActionBounds, action_bounds, "action_bounds")
        self.observation_bounds = _as_params(ObservationBounds, observation_bounds, "observation_bounds")
        sets = _overrides_of(overrides, kwargs)
        self.study = None
        if randomize is not None:
            if scenario is not None:
                raise ValueError("scenario and randomize: give one (a study file is a scenario, it extends one)")
            from ..study import load_study

            self.study = load_study(_study_path(randomize), overrides=sets)
            self.scenario = self.study.scenario
        elif isinstance(scenario, Scenario):
            sc = scenario
            for key, value in sets.items():
                sc = with_override(sc, key, value)
            self.scenario = sc
        else:
            self.scenario = load_scenario(resolve_scenario(str(scenario or DEFAULT_SCENARIO)), sets)
        low, high = self.observation_bounds.low(), self.observation_bounds.high()
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        a_low, a_high = action_space_bounds(action_mode, self.action_bounds)
        self.action_space = spaces.Box(a_low, a_high, dtype=np.float64)
        self._episode: Episode | None = None
        self._controller: PolicyStrategy | None = None
        self.conditions: dict[str, Any] = {}
        """The randomised keys' values of the current episode."""
        self.last_result: RunResult | None = None
        """The bench's result of the last finished episode (traces, metrics)."""
        running = [self.base_name] if action_mode != "offset" else []
        check_strategy_tables(self.scenario, running, import_plugins=True)  # as a run checks them
        self._episode_scenario = self.scenario  # checked now: a bad base or scenario fails at construction
        self._build(self.scenario)

    # ----------------------------------------------------------------- set-up

    def _build(self, scenario: Scenario) -> None:
        """The episode and the controller for ``scenario`` (rebuilt only when it changes)."""
        current = self._episode.scenario if self._episode is not None else None
        if current is not None and scenario == current and scenario.strategy_tables == current.strategy_tables:
            return
        self._controller = make_controller(
            self.action_mode, self.base_name, scenario, self.action_bounds, self.observation_bounds
        )
        self._episode = Episode(scenario)

    def _draw_scenario(self, seed: int | None) -> Scenario:
        sc, self.conditions = draw_scenario(self.scenario, self.study, self.np_random, seed)
        return sc

    @property
    def episode(self) -> Episode:
        """The current :class:`~fuzzy_foaic.bench.loop.Episode` (after :meth:`reset`)."""
        if self._episode is None:
            raise RuntimeError("reset() the environment first")
        return self._episode

    @property
    def controller(self) -> PolicyStrategy:
        """The :class:`~fuzzy_foaic.control.policy.PolicyStrategy` turning actions into offsets."""
        assert self._controller is not None
        return self._controller

    # ----------------------------------------------------------------- Gymnasium API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        scenario = self._draw_scenario(seed)
        self._build(scenario)
        self._episode_scenario = scenario
        ep, ctl = self.episode, self.controller
        ep.reset()
        ctl.reset()
        self.last_result = None
        self._force_scale = self.reward_params.force_scale_n or scenario.force.magnitude_n
        obs = ep.observe()
        info = {"t": obs.t, "f_e": obs.f_e, "f_d": obs.f_d, "x": obs.x, "u": 0.0, "seed": scenario.seed}
        if self.conditions:
            info["conditions"] = dict(self.conditions)
        return ctl.observe(obs.f_obs, obs.f_d), info

    def step(self, action):
        ep, ctl = self.episode, self.controller
        if ep.done:
            raise RuntimeError("the episode is over: reset() the environment")
        k = ep.k
        ctl_action = np.asarray(action, dtype=float)
        u = ctl.act(ctl_action)
        signals = ctl.signals()
        ep.step(u, signals or None)
        terminated = truncated = False
        if ep.done:
            last = ep.traces
            info = {"t": float(last["t"][k]), "f_e": float(last["f_e"][k]), "f_d": float(last["f_d"][k]),
                    "x": float(last["x"][k]), "u": u}  # fmt: skip
            obs = ctl.builder.observe(last["f_obs"][k], last["f_d"][k])
            if ep.stable:
                reward = 0.0
                truncated = True
            else:
                reward = -self.reward_params.cost_cap * (ep.n - k)
                terminated = True
            self.last_result = ep.result(RunSpec(ctl.name, ctl.name, self._episode_scenario), ctl.name,
                                         dataclasses.asdict(ctl.params))  # fmt: skip
            info["metrics"] = {m: (math.nan if v is None else v) for m, v in self.last_result.metrics.items()}
            info["stop_reason"] = ep.stop_reason
            info["stable"] = bool(ep.stable)
        else:
            nxt = ep.observe()
            reward = -self._cost(nxt.f_e, nxt.f_d, nxt.t)
            obs = ctl.observe(nxt.f_obs, nxt.f_d)
            info = {"t": nxt.t, "f_e": nxt.f_e, "f_d": nxt.f_d, "x": nxt.x, "u": u}
        return obs, float(reward), terminated, truncated, info

    def _cost(self, f_e: float, f_d: float, t: float) -> float:
        return period_cost(self.reward_params, self._force_scale, self._episode_scenario, f_e, f_d, t)


def make_controller(
    action_mode: str, base_name: str, scenario: Scenario, action_bounds: ActionBounds, observation_bounds: ObservationBounds
) -> PolicyStrategy:
    """The :class:`~fuzzy_foaic.control.policy.PolicyStrategy` that turns actions into offsets for
    ``scenario`` (its base strategy built by the bench from the scenario's tables)."""
    base = None
    if action_mode != "offset":
        base = build_strategy(base_name, scenario).strategy
    return PolicyStrategy(
        None,
        action_mode,
        base,
        period_s=scenario.timing.period_s,
        contact_stage_s=scenario.timing.contact_stage_s,
        action_bounds=action_bounds,
        observation_bounds=observation_bounds,
        name=f"gym-{action_mode}",
    )


def draw_scenario(scenario: Scenario, study, rng: np.random.Generator, seed: int | None) -> tuple[Scenario, dict]:
    """An episode's scenario: ``scenario`` with the noise seed ``seed mod 2^32`` (drawn from ``rng``
    without one) and, with a study, its varied keys drawn from ``rng``; and those keys' values."""
    noise_seed = seed % SEED_MODULUS if seed is not None else int(rng.integers(SEED_MODULUS))
    sc = scenario
    conditions: dict[str, Any] = {}
    if study is not None:
        u = rng.random(len(study.vary))
        for j, dist in enumerate(study.vary):
            value = dist.value(float(u[j]))
            conditions[dist.key] = value
            sc = with_override(sc, dist.key, value)
    if sc.seed != noise_seed:
        sc = dataclasses.replace(sc, seed=noise_seed)
    return sc, conditions


def period_cost(rp: RewardParams, scale: float, scenario: Scenario, f_e: float, f_d: float, t: float) -> float:
    """The cost of one period (module docstring): ``|f_e - f_d| / F`` plus the weighted overshoot in
    the contact stage, capped at ``cost_cap``."""
    err = f_e - f_d
    cost = abs(err) / scale
    if t < scenario.timing.contact_stage_s and err > 0.0:
        cost += rp.overshoot_weight * err / scale
    return min(rp.cost_cap, cost) if math.isfinite(cost) else rp.cost_cap


__all__ = ["PolishingEnv", "RewardParams", "StrategyError", "ScenarioError"]
