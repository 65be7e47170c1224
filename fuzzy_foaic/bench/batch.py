"""The batched engine: many runs (worlds) in lockstep, a control period at a time (``docs/batch.md``).

:func:`run_lockstep` takes :class:`~fuzzy_foaic.bench.loop.RunSpec` s and gives the same
:class:`~fuzzy_foaic.bench.loop.RunResult` s as :func:`~fuzzy_foaic.bench.loop.run` would, one by
one. The worlds of one call share the control period ``T`` (they step together) and may differ
in everything else: plant, scenario values, seeds, strategy and its parameters, duration. Per
period ``k`` every world still running

1. is observed (its plant's wrist force, the seeded noise, its sensor stages, ``f_d``);
2. gets its offset from its strategy: the built-ins of one structure are one batched strategy
   (:meth:`~fuzzy_foaic.control.strategies.AdmittanceStrategy.stack`), each stepping all its
   worlds in one call; any other strategy (a plug-in with the scalar interface only) runs world
   by world (:class:`~fuzzy_foaic.bench.strategies.ScalarAdapter`);
3. is checked (divergence, limits, contact loss), recorded, commanded and advanced by
   :class:`~fuzzy_foaic.plants.lockstep.PlantBatch` (the inner loop and the physics of all worlds).

A world that fails stops there, reported as its single run would be; the others go on.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control.registry import builtin_names
from ..plants.guard import ForceGuard
from ..plants.lockstep import PlantBatch
from ..plants.sensor import ForceSensorPipeline
from ..scenario import ScenarioError
from .loop import TRACE_NAMES, RunResult, RunSpec, strategy_error
from .metrics import METRIC_NAMES, compute_metrics
from .strategies import StrategyGroups

BATCH_MAX = 1024
"""The most worlds one :func:`run_lockstep` call takes (memory: ~1 MB a PUMA world with traces)."""


@dataclass
class World:
    """One run of the batch: its scenario, its plant's share of the batch and its records."""

    spec: RunSpec
    steps: int
    """Control periods of the run plus one (the last observation): ``timing.steps + 1``."""
    table: np.ndarray
    """(steps, len(TRACE_NAMES)): one row per period, NaN where not reached."""
    rng: np.random.Generator
    noise_std_n: float
    sensor: ForceSensorPipeline | None
    guard: ForceGuard | None
    lost_periods: int = 0
    reached: int = 0
    """Periods recorded so far."""
    stable: bool = True
    stop_reason: str | None = None
    done: bool = False


def _world(spec: RunSpec, rest_force_n: float) -> World:
    sc = spec.scenario
    sensor = ForceSensorPipeline(sc.sensor, sc.timing.period_s)
    sensor.reset(rest_force_n)
    pp = sc.plant
    guard = (
        ForceGuard(pp.force_guard_n, pp.force_guard_release_fraction, pp.force_guard_retract_m_s, sc.timing.period_s)
        if pp.force_guard_n > 0.0
        else None
    )
    steps = sc.timing.steps + 1
    return World(
        spec,
        steps,
        np.full((steps, len(TRACE_NAMES)), np.nan),
        np.random.default_rng(sc.seed),
        sc.sensor.noise_std_n,
        None if sensor.identity else sensor,
        guard,
    )


def _divergence(world: World, t: float, f: float, u: float, x: float, plant_diverged: bool) -> str | None:
    """:meth:`~fuzzy_foaic.bench.loop.Episode._divergence` for one world (the same checks and messages)."""
    sc = world.spec.scenario
    plant, timing = sc.plant, sc.timing
    limit = plant.force_limit_n
    if not math.isfinite(f) or not math.isfinite(u) or not math.isfinite(x) or plant_diverged:
        return f"diverged: non-finite or reset state at t = {t:.3f} s"
    if abs(f) > limit:
        return f"force_limit: contact force {f:.4g} N at t = {t:.3f} s beyond plant.force_limit_n = {limit:g} N"
    if abs(x) > plant.max_excursion_m:
        side = "inside" if x > 0 else "away from"
        return (
            f"runaway: the tip is {abs(x):.4g} m {side} the surface along the normal at t = {t:.3f} s, "
            f"beyond plant.max_excursion_m = {plant.max_excursion_m:g} m"
        )
    if t >= timing.contact_stage_s and f <= 0.0:
        world.lost_periods += 1
        if world.lost_periods * timing.period_s > plant.contact_lost_tolerance_s + 1e-12:
            since = t - (world.lost_periods - 1) * timing.period_s
            return (
                f"contact_lost: no contact force from t = {since:.3f} s to {t:.3f} s in the tracking stage, "
                f"longer than plant.contact_lost_tolerance_s = {plant.contact_lost_tolerance_s:g} s"
            )
    else:
        world.lost_periods = 0
    return None


def _check_batch(specs: Sequence[RunSpec]) -> float:
    if not specs:
        raise ValueError("run_lockstep: no runs")
    if len(specs) > BATCH_MAX:
        raise ValueError(f"run_lockstep: {len(specs)} runs, at most {BATCH_MAX} a batch")
    periods = {s.scenario.timing.period_s for s in specs}
    if len(periods) != 1:
        raise ScenarioError(f"timing.period_s: the worlds of a batch share one control period, got {sorted(periods)}")
    return periods.pop()


def run_lockstep(specs: Sequence[RunSpec], traces: bool = True) -> list[RunResult]:
    """Simulate every run of ``specs`` in lockstep; the results in the order given, each what
    :func:`~fuzzy_foaic.bench.loop.run` gives for it (``docs/batch.md`` says where the numbers can
    differ in the last bits). ``traces = False`` keeps only what the metrics need (``t``, ``f_e``,
    ``f_d``) in the results. The wall-clock metrics are the batch's, shared out evenly."""
    period_s = _check_batch(specs)
    start = time.perf_counter()
    groups = StrategyGroups(specs)
    plants = PlantBatch([s.scenario for s in specs])
    worlds = [_world(s, plants.rest_force(i)) for i, s in enumerate(specs)]
    for i, reason in groups.failed.items():  # a plug-in that failed in its constructor or reset()
        worlds[i].stable, worlds[i].stop_reason, worlds[i].done = False, reason, True
    n = len(worlds)
    f_obs = np.zeros(n)
    f_d = np.zeros(n)
    alive = [i for i, w in enumerate(worlds) if not w.done]
    k = 0
    while alive:
        t = k * period_s
        f_e, x, raw = plants.observe(alive)
        raw = raw.tolist()
        for j, i in enumerate(alive):
            w = worlds[i]
            f = raw[j]
            if w.noise_std_n:
                f += w.noise_std_n * float(w.rng.standard_normal())
            if w.sensor is not None:
                f = w.sensor.process(f, t)
            f_obs[i] = f
            f_d[i] = w.spec.scenario.desired_force(t)
        u, errors = groups.step(f_obs, f_d, k, t)
        commands: list[int] = []
        x_c = np.zeros(len(alive))
        for j, i in enumerate(alive):
            w = worlds[i]
            if i in errors:
                w.stable, w.stop_reason, w.done = False, errors[i], True
                continue
            ui = float(u[i])
            xc = plants.x_r[i] + ui
            if w.guard is not None:
                xc = w.guard.command(float(f_obs[i]), xc, plants.last_command(i))
            sc = w.spec.scenario
            fe, xj = float(f_e[j]), float(x[j])
            w.table[k] = (t, fe, f_obs[i], f_d[i], sc.surface.stiffness(t), xj, xc, ui)
            w.reached = k + 1
            reason = _divergence(w, t, fe, ui, xj, plants.diverged(i))
            if reason is not None:
                w.stable, w.stop_reason, w.done = False, reason, True
            elif k == w.steps - 1:
                w.done = True
            else:
                commands.append(i)
                x_c[len(commands) - 1] = xc
        if commands:
            bad = plants.command(commands, x_c[: len(commands)])
            for i in bad:
                worlds[i].stable = False
                worlds[i].stop_reason = (
                    f"torque_limit: joint torque beyond MuJoCo's limit (1e10) or non-finite at t = {t:.3f} s"
                )
                worlds[i].done = True
            plants.advance([i for i in commands if not worlds[i].done])
        ended = [i for i in alive if worlds[i].done]
        if ended:  # their strategies' lanes step on with a zero force error (not recorded)
            f_obs[ended] = 0.0
            f_d[ended] = 0.0
            alive = [i for i in alive if not worlds[i].done]
        k += 1
    wall = (time.perf_counter() - start) / n
    return [_result(w, plants, i, groups, wall, traces) for i, w in enumerate(worlds)]


def _result(world: World, plants: PlantBatch, i: int, groups: StrategyGroups, wall: float, traces: bool) -> RunResult:
    """The world's :class:`RunResult`, as :meth:`~fuzzy_foaic.bench.loop.Episode.result` builds it."""
    spec, reached = world.spec, world.reached
    names = TRACE_NAMES if traces else ("t", "f_e", "f_d")
    out = {name: np.ascontiguousarray(world.table[:reached, TRACE_NAMES.index(name)]) for name in names}
    signals = groups.signals(i, reached) if traces else {}
    out.update(signals)
    timing = spec.scenario.timing
    bad = np.nonzero(~np.isfinite(out["f_e"]))[0]
    good = slice(0, bad[0] if bad.size else reached)
    if good.stop:
        metrics = compute_metrics(
            out["t"][good],
            out["f_e"][good],
            out["f_d"][good],
            timing.contact_stage_s,
            world.stable,
            wall,
            float(out["t"][-1]) if reached else 0.0,
            period_s=timing.period_s,
        )
    else:
        metrics = dict.fromkeys(METRIC_NAMES)
        metrics.update(stable=world.stable, wall_time_s=wall, real_time_factor=0.0)
    g = world.guard
    metrics.update({"guard_trips": g.trips if g else 0, "guarded_s": g.guarded_s if g else 0.0})
    metrics.update(plants.path_metrics(i, out["t"], timing.contact_stage_s))
    name, parameters = groups.identity(i)
    return RunResult(
        spec,
        out,
        metrics,
        plants.warnings(i),
        None,
        world.stop_reason,
        name or spec.strategy,
        parameters,
        tuple(signals),
    )


def builtin_only(specs: Sequence[RunSpec]) -> bool:
    """Every run's strategy is a built-in (what batches best)."""
    names = set(builtin_names())
    return all(s.strategy in names for s in specs)
