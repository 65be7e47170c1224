"""The batched engine: many runs (worlds) in lockstep, a control period at a time (``docs/batch.md``).

:func:`run_lockstep` takes :class:`~fuzzy_foaic.bench.records.RunSpec` s and gives the same
:class:`~fuzzy_foaic.bench.records.RunResult` s as :func:`~fuzzy_foaic.bench.loop.run` would, one by
one. The worlds of one call share the control period ``T`` (they step together) and may differ
in everything else: plant, scenario values, seeds, strategy and its parameters, duration. Per
period ``k`` every world still running

1. is observed (its plant's wrist force, the seeded noise, its sensor stages, ``f_d``);
2. gets its offset from its strategy: the built-ins of one structure are one batched strategy
   (:meth:`~fuzzy_foaic.control.builtin_laws.BuiltinLaw.batch`), each stepping all its
   worlds in one call; any other strategy (a plug-in with the scalar interface only) runs world
   by world (:class:`~fuzzy_foaic.bench.strategy_groups.ScalarAdapter`);
3. is checked (divergence, limits, contact loss), recorded, commanded and advanced by
   :class:`~fuzzy_foaic.plants.plant_batch.PlantBatch` (the inner loop and the physics of all worlds).

A world that fails stops there, reported as its single run would be; the others go on.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..plants.guard import ForceGuard
from ..plants.plant_batch import BACKENDS, PlantBatch, backend_name, check_backend  # noqa: F401 (the bench's names)
from ..plants.provider import row_selector
from ..plants.sensor import ForceSensorPipeline
from ..scenario import ScenarioError
from .approach import Handover, is_guarded
from .construct import check_runs, nonfinite_offset, strategy_error
from .metrics import record_metrics
from .period_rows import LawRows, finish_rows, laws_rows, noisy_rows, nonfinite_rows, record_rows, refills_due
from .records import TRACE_NAMES, RunResult, RunSpec
from .stops import checks_rows, contact_lost_limit_s, lost_share_limit_s, stop_message
from .strategy_groups import StrategyGroups

BATCH_MAX = 1024
"""The most worlds one :func:`run_lockstep` call takes."""


_BLOCK = 256
"""Periods of noise drawn at once per world (the same numbers as one draw a period)."""


def _desired_values(law, times: np.ndarray) -> np.ndarray:
    """``f_d(t)`` of ``law`` (``(force, contact stage)``) at each of ``times`` (a guarded approach's
    clocks), computed once per distinct time (the worlds of a run share theirs)."""
    if times.min() == times.max():
        return np.full(times.size, law[0].desired(float(times[0]), law[1]))
    distinct, where = np.unique(times, return_inverse=True)  # a few (worlds that stopped keep theirs)
    return np.array([law[0].desired(t, law[1]) for t in distinct.tolist()])[where]


def _shared(values: Sequence, key=None) -> list[tuple[object, np.ndarray]]:
    """``[(value, worlds)]``: the worlds whose values share a ``key`` (default: the value itself),
    each group with its first value (what is computed once a period for them all)."""
    out: dict = {}
    for i, v in enumerate(values):
        out.setdefault(v if key is None else key(v), (v, []))[1].append(i)
    return [(v, np.array(idx, dtype=np.intp)) for v, idx in out.values()]


def _stiffness_law(surface) -> tuple[float, float, float]:
    """What ``surface.stiffness(t)`` depends on (two surfaces alike in it give the same ``k_e(t)``)."""
    return surface.stiffness_n_per_m, surface.stiffness_amplitude_n_per_m, surface.stiffness_frequency_rad_s


def _check_batch(specs: Sequence[RunSpec]) -> float:
    if not specs:
        raise ValueError("run_lockstep: no runs")
    if len(specs) > BATCH_MAX:
        raise ValueError(f"run_lockstep: {len(specs)} runs, at most {BATCH_MAX} a batch")
    periods = {s.scenario.timing.period_s for s in specs}
    if len(periods) != 1:
        raise ScenarioError(f"timing.period_s: the worlds of a batch share one control period, got {sorted(periods)}")
    return periods.pop()


def check_engine_backend(engine: str, backend: str) -> None:
    """A device backend needs the batched engine (``--engine batch``): one line otherwise."""
    if backend != "mujoco" and engine != "batch":
        raise ScenarioError("--backend warp: only with --engine batch (the device steps a batch's worlds together)")


def run_lockstep(
    specs: Sequence[RunSpec], traces: bool = True, backend: str = "mujoco", threads: int = 1
) -> list[RunResult]:
    """Simulate every run of ``specs`` in lockstep; the results in the order given, each what
    :func:`~fuzzy_foaic.bench.loop.run` gives for it (``docs/batch.md`` says where the numbers can
    differ in the last bits). ``traces = False`` keeps only what the metrics need (``t``, ``f_e``,
    ``f_d``) in the results. The wall-clock metrics are the batch's, shared out evenly. ``backend``:
    the physics (:class:`~fuzzy_foaic.plants.plant_batch.PlantBatch`: ``mujoco``, ``warp[:cpu|cuda]``; ``docs/warp.md``);
    ``threads``: the threads of the ``mujoco`` backend's batches (the numbers do not depend on it)."""
    check_runs(specs)  # what the plan refuses (bench.construct.check_runs)
    return Lockstep(specs, traces, backend=backend, threads=threads).run()


class Lockstep:
    """The state of a batch: the plants, the strategies, and per world its records and checks.

    :meth:`run` steps every world to its end. :meth:`observe` and :meth:`act` are its period in
    two halves, for a driver that chooses the offsets itself (``strategies=False``: the vector
    environment, :mod:`fuzzy_foaic.gym.vector_env`); each world keeps its own period count, and
    :meth:`restart` gives a world its next run in place."""

    def __init__(
        self,
        specs: Sequence[RunSpec],
        traces: bool = True,
        strategies: bool = True,
        backend: str = "mujoco",
        threads: int = 1,
    ) -> None:
        self.period_s = _check_batch(specs)
        self.start = time.perf_counter()
        self.specs = list(specs)
        self.traces = traces
        scenarios = [s.scenario for s in specs]
        guarded = [i for i, sc in enumerate(scenarios) if is_guarded(sc)]  # bench.approach
        self.groups = StrategyGroups(specs, signals=traces, waiting=guarded) if strategies else None
        self.plants = PlantBatch(scenarios, backend=backend, threads=threads)
        n = self.n = len(specs)
        self.columns = TRACE_NAMES if traces else ("t", "f_e", "f_d")
        self._sources = np.array([TRACE_NAMES.index(c) for c in self.columns], dtype=np.intp)
        self.steps = np.zeros(n, dtype=np.intp)
        self.table = np.full((n, max(sc.timing.steps for sc in scenarios) + 1, len(self.columns)), np.nan)
        self.k = np.zeros(n, dtype=np.intp)
        """Each world's period (its ``t = k T``)."""
        self.reached = np.zeros(n, dtype=np.intp)
        self.done = np.zeros(n, dtype=bool)
        self.stable = np.ones(n, dtype=bool)
        self.reasons: list[str | None] = [None] * n
        self.lost = np.zeros(n, dtype=np.int64)
        self.lost_total = np.zeros(n, dtype=np.int64)
        for name in ("contact_stage", "force_limit", "excursion", "lost_limit", "lost_share", "noise_std"):
            setattr(self, name, np.zeros(n))
        self.rngs: list[np.random.Generator] = [None] * n  # type: ignore[list-item]
        self.noise = np.zeros((n, _BLOCK))
        self._due = np.zeros(n, dtype=np.intp)
        self.sensors: dict[int, ForceSensorPipeline] = {}
        self.guards: dict[int, ForceGuard] = {}
        self.handover = Handover(n)
        self.signal_tables: list[dict[str, np.ndarray]] = [{} for _ in range(n)]
        """The driver's signals per world (``strategies=False``; the groups keep the strategies')."""
        for i, spec in enumerate(specs):
            self._setup(i, spec)
        self._laws()
        if self.groups is not None:
            for i, reason in self.groups.failed.items():  # a plug-in that failed in its constructor or reset()
                self._fail(i, reason)
        self.f_obs = np.zeros(n)
        self.f_d = np.zeros(n)
        self.k_e = np.zeros(n)
        self.f_e = np.zeros(n)
        self.x = np.zeros(n)
        """The last observation of every world: observed, desired, true force [N], stiffness [N/m], tip [m]."""

    def _setup(self, i: int, spec: RunSpec) -> None:
        """World ``i``'s records, checks, noise, sensor stages and guard for ``spec`` (its plant at rest)."""
        sc = spec.scenario
        self.specs[i] = spec
        self.steps[i] = sc.timing.steps + 1
        if self.steps[i] > self.table.shape[1]:
            grown = np.full((self.n, int(self.steps[i]), len(self.columns)), np.nan)
            grown[:, : self.table.shape[1]] = self.table
            self.table = grown
        self.table[i] = np.nan
        self.k[i] = self.reached[i] = self.lost[i] = self.lost_total[i] = 0
        self.done[i], self.stable[i], self.reasons[i] = False, True, None
        self.contact_stage[i] = sc.timing.contact_stage_s
        self.force_limit[i] = sc.plant.force_limit_n
        self.excursion[i] = sc.plant.max_excursion_m
        self.lost_limit[i] = contact_lost_limit_s(sc)
        self.lost_share[i] = lost_share_limit_s(sc)
        self.noise_std[i] = sc.sensor.noise_std_n
        self.handover.setup(i, sc)
        self.rngs[i] = np.random.default_rng(sc.seed)
        self.signal_tables[i] = {}
        self.sensors.pop(i, None)
        self.guards.pop(i, None)
        sensor = ForceSensorPipeline(sc.sensor, sc.timing.period_s)
        if not sensor.identity:
            sensor.reset(self.plants.rest_force(i))
            self.sensors[i] = sensor
        pp = sc.plant
        if pp.force_guard_n > 0.0:
            self.guards[i] = ForceGuard(
                pp.force_guard_n, pp.force_guard_release_fraction, pp.force_guard_retract_m_s, self.period_s
            )

    def _laws(self) -> None:
        """Every world's force law and surface: their ``f_d(k T)`` and ``k_e(k T)`` tabulated once per
        distinct law (:class:`~fuzzy_foaic.bench.period_rows.LawRows`); a guarded approach's ``f_d``,
        on the handover's clock, computed each period for the worlds sharing its law."""
        steps = self.table.shape[1] + 1
        self.forces, self.surfaces = LawRows(self.n, steps, self.period_s), LawRows(self.n, steps, self.period_s)
        for i in range(self.n):
            self._law(i)
        self._guarded_laws()

    def _law(self, i: int) -> None:
        """World ``i``'s rows of the laws' tables (its scenario's force law and surface)."""
        sc = self.specs[i].scenario
        force = (sc.force, sc.timing.contact_stage_s)
        self.forces.assign(i, force, lambda t: force[0].desired(t, force[1]))
        self.surfaces.assign(i, _stiffness_law(sc.surface), sc.surface.stiffness)

    def _guarded_laws(self) -> None:
        """The worlds sharing a force law (a guarded approach's ``f_d``, computed each period)."""
        self.desired = _shared([(s.scenario.force, s.scenario.timing.contact_stage_s) for s in self.specs]) if self.handover.any else []

    def restart(self, i: int, spec: RunSpec) -> None:
        """World ``i`` starts ``spec`` (the same plant kind and control period) at ``t = 0``."""
        if spec.scenario.timing.period_s != self.period_s:
            raise ScenarioError("timing.period_s: a restarted world keeps the batch's control period")
        self.plants.replace(i, spec.scenario)
        longer = spec.scenario.timing.steps + 2 > self.forces.steps  # a longer run than the tables hold
        self._setup(i, spec)
        if longer:
            self._laws()
        else:
            self._law(i)
            self._guarded_laws()

    def _fail(self, i: int, reason: str) -> None:
        self.stable[i] = False
        self.reasons[i] = reason
        self.done[i] = True

    def run(self, max_periods: int | None = None) -> list[RunResult]:
        """Step every world to its end (``max_periods``: stop after that many periods, the worlds
        then reported as far as they got: for measurements only); their results, in order."""
        alive = np.nonzero(~self.done)[0]
        k = 0
        while alive.size and (max_periods is None or k < max_periods):
            t, _, f_e, x, k_e = self.observe(alive)
            u, errors = self.groups.step(self.f_obs, self.f_d, k, float(t[0]))
            self._nonfinite(alive, u, float(t[0]), errors)
            for i, reason in errors.items():
                self._fail(i, reason)
            if errors:
                keep = ~self.done[alive]
                alive, f_e, x, k_e = alive[keep], f_e[keep], x[keep], k_e[keep]
            if self.act(alive, u[self._sel(alive)], f_e, x, k_e):
                ended = alive[self.done[alive]]  # their strategies' lanes step on with a zero force error (not recorded)
                self.f_obs[ended] = 0.0  # (observe gives them f_d = 0)
                alive = alive[~self.done[alive]]
            k += 1
        wall = (time.perf_counter() - self.start) / self.n
        return [self._result(i, wall) for i in range(self.n)]

    def _nonfinite(self, alive: np.ndarray, u: np.ndarray, t: float, errors: dict[int, str]) -> None:
        """Add to ``errors`` the worlds of ``alive`` whose strategy gave a non-finite offset for
        finite forces (:func:`~fuzzy_foaic.bench.construct.finite_offset`, as the single run)."""
        for i in self._due[: nonfinite_rows(alive, u, self.f_obs, self.f_d, self._due)].tolist():
            if i not in errors:
                errors[i] = strategy_error(nonfinite_offset(u[i]), f"at t = {t:.3f} s")

    def _sel(self, alive: np.ndarray) -> np.ndarray | slice:
        """The index of ``alive`` (ascending) into the batch's arrays (:func:`~fuzzy_foaic.plants.provider.row_selector`)."""
        return row_selector(alive, self.n)

    def observe(self, alive: np.ndarray):
        """The observation of each world of ``alive`` (ascending) at its period: ``(t, f_obs, f_e, x,
        k_e)`` (arrays in ``alive``'s order; ``f_obs`` and ``f_d`` also kept in :attr:`f_obs`,
        :attr:`f_d` for every world)."""
        sel = self._sel(alive)
        k = self.k[sel]
        t = k * self.period_s
        for i in self._due[: refills_due(alive, self.k, self.noise_std, _BLOCK, self._due)].tolist():
            self.noise[i] = self.rngs[i].standard_normal(_BLOCK)  # each world observed once a period
        guarded = self.handover.any
        if guarded:  # a guarded approach: f_d from the handover on
            for law, idx in self.desired:
                self.f_d[idx] = _desired_values(law, self.handover.tau(idx, self.k[idx], self.period_s))
        # every world's k_e and f_d (a world that is done: a zero force error for its strategy's lanes)
        forces, surfaces = self.forces, self.surfaces
        laws_rows(self.k, self.done, not guarded, forces.of, forces.table, surfaces.of, surfaces.table, self.f_d, self.k_e)
        k_e = self.k_e[sel]
        f_e, x, raw = self.plants.observe(alive)
        obs = np.empty(len(alive))
        noisy_rows(alive, self.k, _BLOCK, self.noise_std, self.noise, raw, obs)
        for j in np.nonzero([i in self.sensors for i in alive])[0] if self.sensors else ():
            obs[j] = self.sensors[int(alive[j])].process(float(obs[j]), float(t[j]))
        if guarded:
            now = self.handover.update(alive, k, obs)
            if now.size and self.groups is not None:
                self.groups.release(now)
        self.f_obs[sel] = obs
        self.f_e[sel] = f_e
        self.x[sel] = x
        return t, obs, f_e, x, k_e

    def act(self, alive: np.ndarray, u: np.ndarray, f_e: np.ndarray, x: np.ndarray, k_e: np.ndarray) -> bool:
        """Finish the period of each world of ``alive`` with its offset ``u`` [m] (what
        :meth:`~fuzzy_foaic.bench.loop.Episode.step` does): the guard, the record, the checks, the
        inner loop and the physics; a world that stops is :attr:`done`. Returns whether one did."""
        plants = self.plants
        sel = self._sel(alive)
        k = self.k[sel]
        t = k * self.period_s
        obs = self.f_obs[sel]
        clock = t
        if self.handover.any:  # a guarded approach: the approach's reference, the offset ignored before the handover
            u = np.where(self.handover.waiting(alive), 0.0, u)
            clock = np.where(self.handover.waiting(alive), -np.inf, self.handover.tau(alive, k, self.period_s))
            x_c = self.handover.references(alive, k, self.period_s, plants.references(alive, t)) + u
        else:
            x_c = plants.references(alive, t) + u
        for j in np.nonzero([i in self.guards for i in alive])[0] if self.guards else ():
            i = int(alive[j])
            x_c[j] = self.guards[i].command(float(obs[j]), float(x_c[j]), plants.last_command(i))
        u = np.asarray(u, dtype=float)
        record_rows(alive, k, self.table, self._sources, t, f_e, obs, self.f_d, k_e, x, x_c, u, self.reached)
        stop = self._check(alive, t, f_e, u, x, clock)
        go = np.empty(len(alive), dtype=bool)
        going = finish_rows(alive, k, self.steps, stop, self.done, go)
        ended = going < len(alive)
        if going:
            commanded, x_c = (alive, x_c) if not ended else (alive[go], x_c[go])
            failed = plants.command(commanded, x_c)
            for i in failed:
                at = float(self.k[i]) * self.period_s  # its period's time (t, as its other messages)
                self._fail(i, f"torque_limit: joint torque beyond MuJoCo's limit (1e10) or non-finite at t = {at:.3f} s")
            plants.advance(commanded[~self.done[commanded]] if failed else commanded)
            ended = ended or bool(failed)
        self.k[sel] = k + 1
        return ended

    def record_signals(self, i: int, signals: dict[str, float]) -> None:
        """World ``i``'s signals of its current period (a driver's: ``strategies=False``)."""
        k = int(self.k[i])
        table = self.signal_tables[i]
        for name, value in signals.items():
            arr = table.get(name)
            if arr is None:
                arr = table[name] = np.full(int(self.steps[i]), np.nan)
            arr[k] = value

    def _check(self, alive: np.ndarray, t: np.ndarray, f: np.ndarray, u: np.ndarray, x: np.ndarray,
               clock: np.ndarray) -> np.ndarray:
        """The checks of :meth:`~fuzzy_foaic.bench.loop.Episode._divergence` on every world of
        ``alive`` at once (``clock``: the force law's time, ``-inf`` before a handover); the
        flagged ones fail with its message. Returns the flags."""
        reset = self.plants.resets(alive)
        bad = np.empty(len(alive), dtype=bool)
        stops = checks_rows(alive, f, u, x, reset, clock >= self.contact_stage[self._sel(alive)], self.lost, self.lost_total,
                            self.period_s, self.force_limit, self.excursion, self.lost_limit, self.lost_share, bad)  # fmt: skip
        faults = self.plants.faults(alive)  # the device's buffers overflowed: the cause, before what followed
        if not stops and not faults:
            return bad
        for j, why in faults.items():
            self._fail(int(alive[j]), f"device_overflow: {why} at t = {float(t[j]):.3f} s")
        for j in np.nonzero(bad)[0]:
            if j in faults:
                continue
            i = int(alive[j])
            reason = stop_message(
                self.specs[i].scenario, float(t[j]), float(f[j]), float(u[j]), float(x[j]), bool(reset[j]), int(self.lost[i]),
                int(self.lost_total[i]),
            )
            self._fail(i, reason)
        bad[list(faults)] = True
        return bad

    def result(self, i: int, name: str = "", parameters: dict | None = None) -> RunResult:
        """World ``i``'s result so far (a driver's run: its strategy's table name and parameters)."""
        return self._result(i, (time.perf_counter() - self.start) / self.n, name, parameters)

    def _result(self, i: int, wall: float, name: str = "", parameters: dict | None = None) -> RunResult:
        """World ``i``'s :class:`RunResult`, as :meth:`~fuzzy_foaic.bench.loop.Episode.result` builds it."""
        spec, reached = self.specs[i], int(self.reached[i])
        out = {col: np.ascontiguousarray(self.table[i, :reached, c]) for c, col in enumerate(self.columns)}
        signals = {}
        if self.traces:
            if self.groups is not None:
                signals = self.groups.signals(i, reached)
            else:
                signals = {n: np.ascontiguousarray(a[:reached]) for n, a in self.signal_tables[i].items()}
        out.update(signals)
        timing = spec.scenario.timing
        stable = bool(self.stable[i])
        k_h = int(self.handover.k_h[i]) if self.handover.guarded[i] else None
        metrics, stage = record_metrics(out, timing, stable, wall, self.guards.get(i), k_h)
        self.plants.finish(i)
        metrics.update(self.plants.path_metrics(i, out["t"], stage))
        if self.groups is not None:
            name, parameters = self.groups.identity(i)
        return RunResult(
            spec, out, metrics, self.plants.warnings(i), None, self.reasons[i], name or spec.strategy, parameters or {},
            tuple(signals),
        )
