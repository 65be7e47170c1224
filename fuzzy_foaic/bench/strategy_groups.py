"""The strategies of a batch: built-ins batched by structure, any other strategy world by world.

:class:`StrategyGroups` builds every world's strategy as :func:`~fuzzy_foaic.bench.loop.run` does
(the same validation, the same errors), then groups them:

* the built-ins of one :meth:`~fuzzy_foaic.control.builtin_laws.AdmittanceStrategy.structure` become
  one batched strategy, the law constructed from their parameters as arrays
  (:meth:`~fuzzy_foaic.control.builtin_laws.BuiltinLaw.batch`): one ``step(f_e[n], f_d[n])`` call
  a period for all its worlds;
* a plug-in whose factory offers ``batch(period_s, parameters)`` runs in its own batched form
  (:class:`PluginBatch`), one call a period for its worlds;
* any other strategy (a plug-in with the scalar interface) runs in a :class:`ScalarAdapter`: its
  ``n`` instances stepped one after the other, each checked as the single run checks it, so that
  a plug-in that raises or returns a non-number fails its own world only.

The signals are recorded here, one table per group and signal name.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.builtin_laws import AdmittanceStrategy, builtin
from ..control.registry import builtin_names
from ..scenario import ScenarioError
from .construct import (
    PLUGIN_FAULTS,
    SignalError,
    check_workdir,
    check_workdir_quietly,
    checked_signals,
    construct,
    finite_offset,
    offset_value,
    planned_strategy,
    reraise_if_ours,
    strategy_error,
    workdir_of,
)
from .records import TRACE_SET, RunSpec


class BuiltinGroup:
    """Built-in worlds of one structure, stepped as one batched strategy (a group of one world: its
    own scalar form, whose numbers are its lane's)."""

    def __init__(self, worlds: list[int], strategies: list[AdmittanceStrategy], steps: int) -> None:
        self.worlds = np.array(worlds, dtype=np.intp)
        (period_s,) = {s.period_s for s in strategies}  # one period a batch (run_lockstep checks it)
        self.one = worlds[0] if len(worlds) == 1 else None
        """The group's world where it has one: stepped in its own scalar form (the single run's, whose
        numbers its lane would give), not as a batch of one lane."""
        if self.one is not None:
            self.strategy = strategies[0]
        else:
            groups = [{f.name: getattr(s.params, f.name) for f in dataclasses.fields(s.params)} for s in strategies]
            self.strategy = builtin(strategies[0].name).batch(period_s, groups)  # each world's resolved parameters
        self.strategy.reset()
        self.names = ("sigma", "rho") if steps else ()
        self.tables = {name: np.full((len(worlds), steps), np.nan) for name in self.names}

    def step(self, f_obs: np.ndarray, f_d: np.ndarray, u: np.ndarray, k: int, t: float, errors: dict) -> None:
        if self.one is not None:
            i = self.one
            u[i] = self.strategy.step(float(f_obs[i]), float(f_d[i]))
        else:
            idx = self.worlds
            u[idx] = self.strategy.step(f_obs[idx], f_d[idx])
        if self.names:
            signals = self.strategy.signals()
            for name in self.names:
                self.tables[name][:, k] = signals[name]

    def signals(self, row: int, reached: int) -> dict[str, np.ndarray]:
        return {name: np.ascontiguousarray(self.tables[name][row, :reached]) for name in self.names}


class PluginBatch:
    """Worlds of a plug-in that offers a batched form: ``Factory.batch(period_s, parameters)``,
    ``parameters`` one keyword dict per world (what the factory would take), returning an object
    with ``reset()``, ``step(f_e, f_d) -> u`` on arrays of one lane per world and optionally
    ``signals()`` giving ``{name: array}``. If it raises, or gives something other than
    ``len(worlds)`` real numbers, every world of the group stops with that ``strategy_error``."""

    def __init__(self, worlds: list[int], factory, period_s: float, parameters: list[dict], name: str,
                 steps: int) -> None:  # fmt: skip
        self.worlds = np.array(worlds, dtype=np.intp)
        self.name = name
        self.steps = steps
        self.error: str | None = None
        self.tables: dict[str, np.ndarray] = {}
        self.home = workdir_of(name)
        try:
            self.batch = factory.batch(period_s, parameters)
            self.batch.reset()
            check_workdir(self.home)
            fn = getattr(self.batch, "signals", None)
            self.signal_call = fn if callable(fn) else None
        except PLUGIN_FAULTS as exc:
            check_workdir_quietly(self.home)
            reraise_if_ours(exc, name)
            self.error = strategy_error(exc, "in batch() or reset(), before t = 0")

    def step(self, f_obs: np.ndarray, f_d: np.ndarray, u: np.ndarray, k: int, t: float, errors: dict) -> None:
        if self.error is not None:
            return
        idx = self.worlds
        try:
            out = np.asarray(self.batch.step(f_obs[idx].copy(), f_d[idx].copy()))
            if out.shape != idx.shape or out.dtype.kind not in "fiu":
                raise SignalError(f"batch step() returned {out.dtype} of shape {out.shape}, expected {idx.size} numbers")
            signals = self.signal_call() if self.signal_call is not None else None
            if signals is not None:
                signals = {str(n): np.asarray(v, dtype=float) for n, v in signals.items()}
                for n, v in signals.items():
                    if v.shape != idx.shape or not n or n in TRACE_SET:
                        raise SignalError(f"batch signals()[{n!r}]: expected {idx.size} numbers under a free name")
            check_workdir(self.home)
        except PLUGIN_FAULTS as exc:
            check_workdir_quietly(self.home)
            reraise_if_ours(exc, self.name)
            self.error = strategy_error(exc, f"at t = {t:.3f} s")
            for i in idx.tolist():
                errors[i] = self.error
            return
        u[idx] = out
        for n, v in (signals or {}).items():
            table = self.tables.get(n)
            if table is None:
                table = self.tables[n] = np.full((idx.size, self.steps), np.nan)
            table[:, k] = v

    def signals(self, row: int, reached: int) -> dict[str, np.ndarray]:
        return {n: np.ascontiguousarray(table[row, :reached]) for n, table in self.tables.items()}


class ScalarAdapter:
    """Worlds whose strategy has only the scalar interface: its instances, one per world, stepped
    in turn; a world whose strategy fails stops with that ``strategy_error`` alone."""

    def __init__(self, worlds: list[int], strategies: list, names: list[str], steps: int) -> None:
        self.worlds = worlds
        self.strategies = strategies
        self.names = names
        self.steps = steps
        self.signal_calls = [
            fn if callable(fn := getattr(s, "signals", None)) else None for s in strategies
        ]
        self.tables: list[dict[str, np.ndarray]] = [{} for _ in worlds]
        self.dead: set[int] = set()
        self.waiting: set[int] = set()
        """Worlds not stepped yet (a guarded approach before its handover: the strategy stays as reset)."""
        self.home = next((h for h in map(workdir_of, names) if h is not None), None)

    def step(self, f_obs: np.ndarray, f_d: np.ndarray, u: np.ndarray, k: int, t: float, errors: dict) -> None:
        for row, i in enumerate(self.worlds):
            if row in self.dead or i in self.waiting:
                continue
            name = self.names[row]
            try:
                value = self.strategies[row].step(float(f_obs[i]), float(f_d[i]))
                if type(value) is not float:
                    value = offset_value(value)
                if not math.isfinite(value):
                    value = finite_offset(value, float(f_obs[i]), float(f_d[i]))
                signals = self.signal_calls[row]
                s = signals() if signals is not None else None
                if self.home is not None:
                    check_workdir(self.home)
            except PLUGIN_FAULTS as exc:
                check_workdir_quietly(self.home)
                reraise_if_ours(exc, name)
                errors[i] = strategy_error(exc, f"at t = {t:.3f} s")
                self.dead.add(row)
                continue
            if s is not None:
                try:
                    self._record(row, k, s)
                except SignalError as exc:
                    errors[i] = strategy_error(exc, f"at t = {t:.3f} s")
                    self.dead.add(row)
                    continue
            u[i] = value

    def _record(self, row: int, k: int, signals) -> None:
        """Row ``k`` of the signals (:func:`~fuzzy_foaic.bench.construct.checked_signals`)."""
        values = checked_signals(signals)
        table = self.tables[row]
        for name, value in values:
            arr = table.get(name)
            if arr is None:
                arr = table[name] = np.full(self.steps, np.nan)
            arr[k] = value

    def signals(self, row: int, reached: int) -> dict[str, np.ndarray]:
        return {name: np.ascontiguousarray(arr[:reached]) for name, arr in self.tables[row].items()}  # first-seen order


def _planned(spec: RunSpec, resolved: dict[tuple, tuple]) -> tuple[str, Any, dict, Any]:
    """:func:`~fuzzy_foaic.bench.construct.planned_strategy` of ``spec``, validated once for the
    worlds of one build that share a strategy and its scenario's very tables (many seeds of one
    scenario: ``resolved`` holds them during the build; the Params are frozen, each world gets its
    own keyword dict)."""
    if spec.params is not None:
        return planned_strategy(spec)
    key = (spec.strategy, id(spec.scenario.strategy), id(spec.scenario.strategy_tables))
    found = resolved.get(key)
    if found is None:
        found = resolved[key] = planned_strategy(spec)
    name, factory, kwargs, params = found
    return name, factory, dict(kwargs), params


class StrategyGroups:
    """Every world's strategy, built and grouped (module docstring)."""

    def __init__(self, specs: Sequence[RunSpec], signals: bool = True, waiting: Sequence[int] = ()) -> None:
        """``waiting``: worlds whose strategy is not stepped until :meth:`release` (a guarded
        approach); each steps through its own scalar instance, as its single run does."""
        waiting = set(waiting)
        steps = max(s.scenario.timing.steps for s in specs) + 1
        builtin_steps = steps if signals else 0  # the built-ins' sigma and rho kept only with traces
        builtins = set(builtin_names())
        self.failed: dict[int, str] = {}
        """World -> ``strategy_error`` stop reason of a strategy that failed before ``t = 0``."""
        self._identity: list[tuple[str, dict]] = []
        batched: dict[tuple, list[tuple[int, AdmittanceStrategy]]] = {}
        scalar: list[tuple[int, object, str]] = []
        plugins: dict[tuple, list[tuple[int, dict]]] = {}
        factories: dict[tuple, tuple] = {}
        resolved: dict[tuple, tuple] = {}
        for i, spec in enumerate(specs):
            name, factory, kwargs, params = _planned(spec, resolved)
            when = "in the constructor, before t = 0"
            home = workdir_of(name)
            try:
                built = construct(name, factory, kwargs, params, spec.scenario.timing.period_s)
                when = "in reset(), before t = 0"
                built.strategy.reset()
                check_workdir(home)
            except ScenarioError:
                raise
            except PLUGIN_FAULTS as exc:
                check_workdir_quietly(home)
                reraise_if_ours(exc, name)
                self.failed[i] = strategy_error(exc, when)
                used = dataclasses.asdict(params) if params is not None else dict(kwargs)
                self._identity.append((name, used))
                continue
            self._identity.append((built.name, built.parameters))
            strategy = built.strategy
            if i in waiting:
                scalar.append((i, strategy, name))
            elif spec.strategy in builtins and type(strategy) is AdmittanceStrategy:
                batched.setdefault(strategy.structure(), []).append((i, strategy))
            elif callable(getattr(factory, "batch", None)):  # a plug-in's own batched form
                key = (spec.strategy, spec.scenario.timing.period_s)
                plugins.setdefault(key, []).append((i, kwargs))
                factories[key] = (factory, name)
            else:
                scalar.append((i, strategy, name))
        self.groups: list[BuiltinGroup | PluginBatch | ScalarAdapter] = [
            BuiltinGroup([i for i, _ in members], [s for _, s in members], builtin_steps) for members in batched.values()
        ]
        for key, members in plugins.items():
            factory, name = factories[key]
            group = PluginBatch([i for i, _ in members], factory, key[1], [kw for _, kw in members], name, steps)
            for i, _ in members:
                if group.error is not None:
                    self.failed[i] = group.error
            self.groups.append(group)
        self._scalar = None
        if scalar:
            self._scalar = ScalarAdapter([i for i, _, _ in scalar], [s for _, s, _ in scalar],
                                         [n for _, _, n in scalar], steps)
            self._scalar.waiting = {i for i, _, _ in scalar if i in waiting}
            self.groups.append(self._scalar)
        self._where: dict[int, tuple[int, int]] = {}
        for g, group in enumerate(self.groups):
            for row, i in enumerate(group.worlds):
                self._where[int(i)] = (g, row)
        self._u = np.zeros(len(specs))

    def step(self, f_obs: np.ndarray, f_d: np.ndarray, k: int, t: float) -> tuple[np.ndarray, dict[int, str]]:
        """Every group's offsets ``u`` [m] for period ``k`` (a world that is done gets a zero
        force error); the worlds whose strategy failed now, with their stop reasons."""
        errors: dict[int, str] = {}
        for group in self.groups:
            group.step(f_obs, f_d, self._u, k, t, errors)
        return self._u, errors

    def release(self, worlds) -> None:
        """Step the strategies of ``worlds`` from now on (their guarded approach handed over)."""
        if self._scalar is not None:
            self._scalar.waiting.difference_update(int(i) for i in worlds)

    def signals(self, i: int, reached: int) -> dict[str, np.ndarray]:
        """World ``i``'s signals up to ``reached`` periods."""
        where = self._where.get(i)
        if where is None:
            return {}
        g, row = where
        return self.groups[g].signals(row, reached)

    def identity(self, i: int) -> tuple[str, dict]:
        """World ``i``'s strategy table name and the parameters it was built with."""
        return self._identity[i]
