"""The simulation loop, one piece of code for every scenario, plant and strategy.

Per control period ``k`` (``t = k T``):

1. observe the wrist force along ``n`` (plus seeded sensor noise) and ``f_d(t)``;
2. ``u = strategy.step(f_obs, f_d)``; commanded tip ``x_c = x_r + u``;
3. inner loop: computed torque + PD towards ``x_c`` (torque held for ``T``);
4. physics substeps, the surface stiffness following ``k_e(t)``.

The run stops early when it diverges (non-finite state, or contact force
beyond ``plant.force_limit_n``) and is reported ``stable = false``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .metrics import compute_metrics
from .plant import make_plant
from .scenario import Scenario, with_override
from .strategies import build, strategy_names

TRACE_NAMES = ("t", "f_e", "f_obs", "f_d", "k_e", "x", "x_c", "u", "sigma", "rho")
"""Sampled signals of a run, one value per control period: time [s], true and observed
normal force [N], desired force [N], surface stiffness [N/m], tip and commanded tip
position along ``n`` relative to the true surface [m], offset ``u`` [m], ``sigma``, ``rho`` [m/s]."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a bench: a strategy on a (possibly swept) scenario."""

    label: str
    strategy: str
    scenario: Scenario
    overrides: tuple[tuple[str, float], ...] = ()


@dataclass
class RunResult:
    spec: RunSpec
    traces: dict[str, np.ndarray]
    metrics: dict
    warnings: dict[str, int] = field(default_factory=dict)
    scene: dict[str, np.ndarray] | None = None
    stop_reason: str | None = None
    """Why an unstable run stopped early (``None`` for a stable run)."""
    """With ``capture_scene``: ``body_pos`` (n, nbody, 3) and ``body_quat`` (n, nbody, 4, w x y z)
    in the world frame, ``contact_pos`` (n, 3) (NaN without contact), ``normal`` (3,)."""


def expand_runs(scenario: Scenario, strategies: list[str] | None = None) -> list[RunSpec]:
    """The runs of a scenario: every (selected) strategy, or its sweep."""
    if scenario.sweep is None:
        names = strategies or strategy_names()
        return [RunSpec(n, n, scenario) for n in names]
    sw = scenario.sweep
    runs = [RunSpec(n, n, scenario) for n in sw.include if not strategies or n in strategies]
    if not strategies or sw.strategy in strategies:
        key = sw.parameter.rsplit(".", 1)[-1]
        for value in sw.values:
            variant = with_override(scenario, sw.parameter, value)
            runs.append(RunSpec(f"{sw.strategy}[{key}={value:g}]", sw.strategy, variant, ((sw.parameter, value),)))
    return runs


def run(spec: RunSpec, capture_scene: bool = False) -> RunResult:
    """Simulate one run; deterministic for a given scenario (and its seed).

    ``capture_scene`` also keeps every body's pose and the contact point each
    period (for the Rerun recordings); it does not change the run.
    """
    scenario = spec.scenario
    timing = scenario.timing
    plant = make_plant(scenario)
    strategy = build(spec.strategy, scenario.strategy)
    rng = np.random.default_rng(scenario.seed)
    noise_std = scenario.sensor.noise_std_n
    force_limit = scenario.plant.force_limit_n
    x_r = plant.reference_position
    n = timing.steps + 1
    traces = {name: np.full(n, np.nan) for name in TRACE_NAMES}
    tr_t, tr_fe, tr_fo, tr_fd, tr_ke = (traces[k] for k in ("t", "f_e", "f_obs", "f_d", "k_e"))
    tr_x, tr_xc, tr_u, tr_s, tr_rho = (traces[k] for k in ("x", "x_c", "u", "sigma", "rho"))
    period = timing.period_s
    data = plant.data
    if capture_scene:
        nbody = plant.model.nbody
        body_pos = np.full((n, nbody, 3), np.nan)
        body_quat = np.full((n, nbody, 4), np.nan)
        contact_pos = np.full((n, 3), np.nan)
    stable = True
    stop_reason = None
    reached = n
    start = time.perf_counter()
    for k in range(n):
        t = k * period
        f_true = plant.contact_force()
        f_obs = plant.observed_force()
        if noise_std:
            f_obs += noise_std * float(rng.standard_normal())
        f_d = scenario.desired_force(t)
        u = strategy.step(f_obs, f_d)
        x_c = x_r + u
        tr_t[k] = t
        tr_fe[k] = f_true
        tr_fo[k] = f_obs
        tr_fd[k] = f_d
        tr_ke[k] = scenario.surface.stiffness(t)
        tr_x[k] = plant.tip_normal_position()
        tr_xc[k] = x_c
        tr_u[k] = u
        tr_s[k] = strategy.sigma
        tr_rho[k] = strategy.rho
        if capture_scene:
            body_pos[k] = data.xpos
            body_quat[k] = data.xquat
            if data.ncon:
                contact_pos[k] = data.contact.pos[0]
        if not (math.isfinite(f_true) and abs(f_true) <= force_limit and math.isfinite(u)) or plant.diverged():
            stable = False
            if not math.isfinite(f_true) or not math.isfinite(u) or plant.diverged():
                stop_reason = f"non-finite or reset state at t = {t:.3f} s"
            else:
                stop_reason = (
                    f"contact force {f_true:.4g} N at t = {t:.3f} s beyond plant.force_limit_n = {force_limit:g} N"
                )
            reached = k + 1
            break
        if k == n - 1:
            break
        plant.command(x_c)
        if not plant.command_is_finite():
            stable = False
            stop_reason = f"joint torque beyond MuJoCo's limit (1e10) or non-finite at t = {t:.3f} s"
            reached = k + 1
            break
        plant.advance()
    wall = time.perf_counter() - start
    if reached < n:
        traces = {name: arr[:reached] for name, arr in traces.items()}
    bad = np.nonzero(~np.isfinite(traces["f_e"]))[0]
    good = slice(0, bad[0] if bad.size else len(traces["t"]))  # metrics over the finite samples
    metrics = compute_metrics(
        traces["t"][good],
        traces["f_e"][good],
        traces["f_d"][good],
        timing.contact_stage_s,
        stable,
        wall,
        float(traces["t"][-1]),
    )
    scene = None
    if capture_scene:
        scene = {
            "body_pos": body_pos[:reached],
            "body_quat": body_quat[:reached],
            "contact_pos": contact_pos[:reached],
            "normal": plant.normal.copy(),
        }
    return RunResult(spec, traces, metrics, plant.warnings(), scene, stop_reason)
