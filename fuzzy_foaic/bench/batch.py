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

import time
from collections.abc import Sequence

import numpy as np

from ..control.registry import builtin_names
from ..plants.guard import ForceGuard
from ..plants.lockstep import PlantBatch
from ..plants.sensor import ForceSensorPipeline
from ..scenario import ScenarioError
from .loop import TRACE_NAMES, RunResult, RunSpec, run_metrics, stop_message
from .strategies import StrategyGroups

BATCH_MAX = 1024
"""The most worlds one :func:`run_lockstep` call takes."""


_BLOCK = 256
"""Periods of noise drawn at once per world (the same numbers as one draw a period)."""


def _shared(values: Sequence) -> list[tuple[object, np.ndarray]]:
    """``[(value, worlds)]``: the worlds that share each distinct value (computed once a period)."""
    out: dict = {}
    for i, v in enumerate(values):
        out.setdefault(v, []).append(i)
    return [(v, np.array(idx, dtype=np.intp)) for v, idx in out.items()]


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
    return Lockstep(specs, traces).run()


class Lockstep:
    """The state of a batch: the plants, the strategies, and per world its records and checks."""

    def __init__(self, specs: Sequence[RunSpec], traces: bool = True) -> None:
        self.period_s = _check_batch(specs)
        self.start = time.perf_counter()
        self.specs = list(specs)
        self.traces = traces
        scenarios = [s.scenario for s in specs]
        self.groups = StrategyGroups(specs, signals=traces)
        self.plants = PlantBatch(scenarios)
        n = self.n = len(specs)
        self.steps = np.array([sc.timing.steps + 1 for sc in scenarios])
        self.columns = TRACE_NAMES if traces else ("t", "f_e", "f_d")
        self.table = np.full((n, int(self.steps.max()), len(self.columns)), np.nan)
        self.reached = np.zeros(n, dtype=np.intp)
        self.done = np.zeros(n, dtype=bool)
        self.stable = np.ones(n, dtype=bool)
        self.reasons: list[str | None] = [None] * n
        self.lost = np.zeros(n, dtype=np.int64)
        col = np.array
        self.contact_stage = col([sc.timing.contact_stage_s for sc in scenarios])
        self.force_limit = col([sc.plant.force_limit_n for sc in scenarios])
        self.excursion = col([sc.plant.max_excursion_m for sc in scenarios])
        self.lost_limit = col([sc.plant.contact_lost_tolerance_s + 1e-12 for sc in scenarios])
        self.noise_std = col([sc.sensor.noise_std_n for sc in scenarios])
        self.noisy = np.nonzero(self.noise_std)[0]
        self.rngs = [np.random.default_rng(sc.seed) for sc in scenarios]
        self.noise = np.zeros((n, _BLOCK))
        self.sensors: dict[int, ForceSensorPipeline] = {}
        self.guards: dict[int, ForceGuard] = {}
        for i, sc in enumerate(scenarios):
            sensor = ForceSensorPipeline(sc.sensor, sc.timing.period_s)
            if not sensor.identity:
                sensor.reset(self.plants.rest_force(i))
                self.sensors[i] = sensor
            pp = sc.plant
            if pp.force_guard_n > 0.0:
                self.guards[i] = ForceGuard(
                    pp.force_guard_n, pp.force_guard_release_fraction, pp.force_guard_retract_m_s, self.period_s
                )
        self.desired = _shared([(sc.force, sc.timing.contact_stage_s) for sc in scenarios])
        self.stiffness = _shared([sc.surface for sc in scenarios])
        for i, reason in self.groups.failed.items():  # a plug-in that failed in its constructor or reset()
            self._fail(i, reason)

    def _fail(self, i: int, reason: str) -> None:
        self.stable[i] = False
        self.reasons[i] = reason
        self.done[i] = True

    def run(self, max_periods: int | None = None) -> list[RunResult]:
        """Step every world to its end (``max_periods``: stop after that many periods, the worlds
        then reported as far as they got: for measurements only); their results, in order."""
        n, plants, period_s = self.n, self.plants, self.period_s
        f_obs = np.zeros(n)
        f_d = np.zeros(n)
        k_e = np.zeros(n)
        alive = np.nonzero(~self.done)[0]
        k = 0
        while alive.size and (max_periods is None or k < max_periods):
            t = k * period_s
            if k % _BLOCK == 0:
                for i in self.noisy:
                    self.noise[i] = self.rngs[i].standard_normal(_BLOCK)
            for (force, stage), idx in self.desired:
                f_d[idx] = force.desired(t, stage)
            for surface, idx in self.stiffness:
                k_e[idx] = surface.stiffness(t)
            f_e, x, raw = plants.observe(alive)
            obs = raw + self.noise_std[alive] * self.noise[alive, k % _BLOCK]
            for j in np.nonzero([i in self.sensors for i in alive])[0] if self.sensors else ():
                obs[j] = self.sensors[int(alive[j])].process(float(obs[j]), t)
            f_obs[alive] = obs
            u, errors = self.groups.step(f_obs, f_d, k, t)
            for i, reason in errors.items():
                self._fail(i, reason)
            if errors:
                keep = ~self.done[alive]
                alive, f_e, x, obs = alive[keep], f_e[keep], x[keep], obs[keep]
            u_a = u[alive]
            x_c = plants.x_r[alive] + u_a
            for j in np.nonzero([i in self.guards for i in alive])[0] if self.guards else ():
                i = int(alive[j])
                x_c[j] = self.guards[i].command(float(obs[j]), float(x_c[j]), plants.last_command(i))
            row = {"t": t, "f_e": f_e, "f_obs": obs, "f_d": f_d[alive], "k_e": k_e[alive], "x": x, "x_c": x_c, "u": u_a}
            self.table[alive, k] = np.stack([np.broadcast_to(row[c], alive.shape) for c in self.columns], axis=1)
            self.reached[alive] = k + 1
            stop = self._check(alive, t, f_e, u_a, x)
            last = k == self.steps[alive] - 1
            self.done[alive[last]] = True
            go = ~stop & ~last
            if go.any():
                commanded = alive[go]
                for i in plants.command(commanded, x_c[go]):
                    self._fail(i, f"torque_limit: joint torque beyond MuJoCo's limit (1e10) or non-finite at t = {t:.3f} s")
                plants.advance(commanded[~self.done[commanded]])
            ended = alive[self.done[alive]]
            if ended.size:  # their strategies' lanes step on with a zero force error (not recorded)
                f_obs[ended] = 0.0
                f_d[ended] = 0.0
                alive = alive[~self.done[alive]]
            k += 1
        plants.finish()
        wall = (time.perf_counter() - self.start) / n
        return [self._result(i, wall) for i in range(n)]

    def _check(self, alive: np.ndarray, t: float, f: np.ndarray, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The checks of :meth:`~fuzzy_foaic.bench.loop.Episode._divergence` on every world of
        ``alive`` at once; the flagged ones fail with its message. Returns the flags."""
        reset = self.plants.resets(alive)
        bad = ~(np.isfinite(f) & np.isfinite(u) & np.isfinite(x)) | reset
        bad |= np.abs(f) > self.force_limit[alive]
        bad |= np.abs(x) > self.excursion[alive]
        out = (t >= self.contact_stage[alive]) & (f <= 0.0)
        lost = np.where(out, self.lost[alive] + 1, 0)
        self.lost[alive] = lost
        bad |= out & (lost * self.period_s > self.lost_limit[alive])
        for j in np.nonzero(bad)[0]:
            i = int(alive[j])
            reason = stop_message(self.specs[i].scenario, t, float(f[j]), float(u[j]), float(x[j]), bool(reset[j]), int(lost[j]))
            self._fail(i, reason)
        return bad

    def _result(self, i: int, wall: float) -> RunResult:
        """World ``i``'s :class:`RunResult`, as :meth:`~fuzzy_foaic.bench.loop.Episode.result` builds it."""
        spec, reached = self.specs[i], int(self.reached[i])
        out = {name: np.ascontiguousarray(self.table[i, :reached, c]) for c, name in enumerate(self.columns)}
        signals = self.groups.signals(i, reached) if self.traces else {}
        out.update(signals)
        timing = spec.scenario.timing
        stable = bool(self.stable[i])
        metrics = run_metrics(out, reached, timing, stable, wall)
        g = self.guards.get(i)
        metrics.update({"guard_trips": g.trips if g else 0, "guarded_s": g.guarded_s if g else 0.0})
        metrics.update(self.plants.path_metrics(i, out["t"], timing.contact_stage_s))
        name, parameters = self.groups.identity(i)
        return RunResult(
            spec, out, metrics, self.plants.warnings(i), None, self.reasons[i], name or spec.strategy, parameters, tuple(signals)
        )


def builtin_only(specs: Sequence[RunSpec]) -> bool:
    """Every run's strategy is a built-in (what batches best)."""
    names = set(builtin_names())
    return all(s.strategy in names for s in specs)
