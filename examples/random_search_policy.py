"""A tiny, dependency-free learner on the Gymnasium environment: random search over a linear residual policy.

The policy corrects Fuzzy-FO-AIC's offset on the 1-DOF slider (``action_mode="residual"``):

    a = residual_m * clip(theta . phi(obs), -1, 1)

with ``phi`` the observation made dimensionless (force error over the scenario's
force, the desired force's rate, the offset and its rate, the contact flag) and a
bias. The reward weighs the contact-stage overshoot by 10 (the env's default is 1):
the paper's criterion is overshoot suppression. Learning is basic random search (Mania, Guy and Recht 2018,
"Simple random search provides a competitive approach to reinforcement
learning", ARS V1): each iteration evaluates ``theta +- nu delta`` for a few
random directions ``delta`` and steps along the return differences; the step is
kept only when the new policy's return beats the current one (else the step
size halves), so the result never falls below its start, the zero policy, which
IS Fuzzy-FO-AIC. Numpy and the project only.

Run it::

    .venv/bin/python examples/random_search_policy.py                 # ~300 episodes, then the bench table
    .venv/bin/python examples/random_search_policy.py --iterations 10 --out learned.json

It prints the return of the start and of the learned policy, writes the learned
policy (JSON), and runs it through the bench (``fuzzy_foaic.bench.runner.run_bench``)
next to the six laws on the full-length scenario, printing the Markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fuzzy_foaic import PolicyStrategy
from fuzzy_foaic.control.policy import OBSERVATION_NAMES
from fuzzy_foaic.gym import PolishingEnv

IDX = {name: i for i, name in enumerate(OBSERVATION_NAMES)}
FEATURES = ("error", "f_d_rate", "u", "u_rate", "contact", "bias")


class LinearResidualPolicy:
    """``a = residual_m * clip(theta . phi(obs), -1, 1)``; ``phi`` in :data:`FEATURES` order.

    Args:
        theta: one weight per feature.
        force_scale_n: the force the errors and rates are divided by [N].
        residual_m: the largest correction [m] (the env's ``action_bounds.residual_m``).
    """

    OFFSET_SCALE_M = 0.005
    VELOCITY_SCALE_M_S = 0.05

    def __init__(self, theta, force_scale_n: float = 10.0, residual_m: float = 0.005) -> None:
        self.theta = np.asarray(theta, dtype=float)
        if self.theta.shape != (len(FEATURES),):
            raise ValueError(f"theta: expected {len(FEATURES)} weights ({', '.join(FEATURES)})")
        self.force_scale_n = float(force_scale_n)
        self.residual_m = float(residual_m)

    def features(self, obs: np.ndarray) -> np.ndarray:
        f = self.force_scale_n
        return np.array([
            (obs[IDX["f_d"]] - obs[IDX["f_obs"]]) / f,
            obs[IDX["f_d_rate"]] / f,
            obs[IDX["u"]] / self.OFFSET_SCALE_M,
            obs[IDX["u_rate"]] / self.VELOCITY_SCALE_M_S,
            obs[IDX["contact"]],
            1.0,
        ])  # fmt: skip

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        z = float(self.theta @ self.features(obs))
        return np.array([self.residual_m * min(1.0, max(-1.0, z))])

    def to_json(self) -> dict:
        return {"features": list(FEATURES), "theta": self.theta.tolist(), "force_scale_n": self.force_scale_n,
                "residual_m": self.residual_m}  # fmt: skip

    @classmethod
    def from_json(cls, doc: dict) -> LinearResidualPolicy:
        return cls(doc["theta"], doc["force_scale_n"], doc["residual_m"])


OVERSHOOT_WEIGHT = 10.0


def training_env(scenario: str = "onedof-sine", duration_s: float = 2.0, overshoot_weight: float = OVERSHOOT_WEIGHT):
    """The residual-mode environment the policy learns in: ``scenario`` cut to ``duration_s`` [s]
    (contact stage ``min(1, duration_s / 2)`` s)."""
    return PolishingEnv(
        scenario,
        action_mode="residual",
        base="fuzzy-fo-aic",
        reward={"overshoot_weight": overshoot_weight},
        overrides={"timing.duration_s": duration_s, "timing.contact_stage_s": min(1.0, duration_s / 2)},
    )


def episode_return(env: PolishingEnv, policy, seed: int = 0) -> float:
    """The return of one episode of ``policy`` (reset with ``seed``)."""
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return total


@dataclass
class TrainResult:
    theta: np.ndarray
    start_return: float
    final_return: float
    episodes: int
    history: list[float]
    """The current policy's return after each iteration."""


def train(
    env: PolishingEnv,
    iterations: int = 30,
    directions: int = 4,
    noise: float = 0.3,
    step_size: float = 0.5,
    seed: int = 0,
) -> TrainResult:
    """Basic random search with acceptance (see the module docstring); deterministic for ``seed``.

    Each iteration costs ``2 directions + 1`` episodes; the start (``theta = 0``) one more.
    """
    rng = np.random.default_rng(seed)
    scale = env.scenario.force.magnitude_n
    residual = env.action_bounds.residual_m
    theta = np.zeros(len(FEATURES))
    current = episode_return(env, LinearResidualPolicy(theta, scale, residual))
    start, episodes, history = current, 1, []
    for _ in range(iterations):
        deltas = rng.standard_normal((directions, theta.size))
        plus = np.array([episode_return(env, LinearResidualPolicy(theta + noise * d, scale, residual)) for d in deltas])
        minus = np.array(
            [episode_return(env, LinearResidualPolicy(theta - noise * d, scale, residual)) for d in deltas]
        )
        episodes += 2 * directions
        spread = float(np.std(np.concatenate([plus, minus]))) or 1.0
        candidate = theta + step_size / (directions * spread) * ((plus - minus) @ deltas)
        value = episode_return(env, LinearResidualPolicy(candidate, scale, residual))
        episodes += 1
        best = int(np.argmax(np.maximum(plus, minus)))
        probe_value = max(plus[best], minus[best])
        if probe_value > value:  # a probe beat the step: take the probe
            sign = 1.0 if plus[best] >= minus[best] else -1.0
            candidate, value = theta + sign * noise * deltas[best], probe_value
        if value > current:
            theta, current = candidate, value
        else:
            step_size *= 0.5
            noise *= 0.7
        history.append(current)
    return TrainResult(theta, start, current, episodes, history)


def learned_strategy(policy: LinearResidualPolicy, name: str = "random-search") -> PolicyStrategy:
    """The learned policy as a strategy (residual on Fuzzy-FO-AIC), ready for the bench."""
    return PolicyStrategy(policy, mode="residual", base="fuzzy-fo-aic", name=name)


def bench_table(policy: LinearResidualPolicy, scenario: str = "onedof-sine", name: str = "random-search") -> str:
    """The six laws and the learned policy on ``scenario`` (full length), as the bench's Markdown table."""
    from fuzzy_foaic.bench.results import markdown_tables
    from fuzzy_foaic.bench.runner import plan, resolve_scenario, run_bench
    from fuzzy_foaic.control.registry import available, builtin_names, register
    from fuzzy_foaic.scenario import load_scenario

    if name not in available():
        register(learned_strategy(policy, name), name)  # this process only: run with jobs = 1
    specs = plan([load_scenario(resolve_scenario(scenario))], [*builtin_names(), name])
    records = run_bench(specs, None, jobs=1)
    return markdown_tables(records)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="onedof-sine", help="training and bench scenario (default onedof-sine)")
    ap.add_argument("--duration", type=float, default=2.0, help="training episode length [s] (default 2)")
    ap.add_argument("--iterations", type=int, default=33, help="iterations (9 episodes each with 4 directions)")
    ap.add_argument("--directions", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--overshoot-weight", type=float, default=OVERSHOOT_WEIGHT, help="reward.overshoot_weight (default 10)"
    )
    ap.add_argument("--out", type=Path, default=Path("random_search_policy.json"), help="the learned policy (JSON)")
    ap.add_argument("--no-bench", action="store_true", help="skip the bench table")
    args = ap.parse_args(argv)
    env = training_env(args.scenario, args.duration, args.overshoot_weight)
    t0 = time.perf_counter()
    result = train(env, args.iterations, args.directions, seed=args.seed)
    wall = time.perf_counter() - t0
    print(f"{result.episodes} episodes of {args.duration:g} s in {wall:.1f} s")
    print(f"return: start (Fuzzy-FO-AIC alone) {result.start_return:.3f}, learned {result.final_return:.3f}")
    print("theta:", dict(zip(FEATURES, np.round(result.theta, 4).tolist())))
    policy = LinearResidualPolicy(result.theta, env.scenario.force.magnitude_n, env.action_bounds.residual_m)
    args.out.write_text(json.dumps(policy.to_json(), indent=2) + "\n")
    print(f"wrote {args.out}")
    if not args.no_bench:
        print()
        print(bench_table(policy, args.scenario))
    return 0


if __name__ == "__main__":
    sys.exit(main())
