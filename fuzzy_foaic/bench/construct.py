"""A run's strategy built from its scenario: the parameters validated, a plug-in's faults worded.

:func:`strategy_kwargs` resolves a strategy name and validates its ``[strategy.<name>]`` table
(over the shared groups); :func:`build_strategy` builds it with the scenario's period;
:func:`check_strategy_tables` refuses, before any run, a table that names no strategy. A
plug-in that raises or gives a non-number makes its run a failed one
(:func:`strategy_error`); a built-in's exception is this package's bug (:func:`reraise_if_ours`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import inspect
import math
import numbers
import os
import signal
import sys
import threading
import typing
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.builtin_laws import GROUP_NAMES, BuiltinLaw
from ..control.interface import Strategy
from ..control.params import build_params
from ..control.registry import IMPORT_FAULTS, StrategyError, available, builtin_names, resolve
from ..scenario import Scenario, ScenarioError, scenario_tables, validate_scenario
from .records import TRACE_SET


@dataclass(frozen=True)
class BuiltStrategy:
    strategy: Strategy
    name: str
    parameters: dict


def strategy_kwargs(spec: str, scenario: Scenario) -> tuple[str, Any, dict, Any]:
    """Resolve ``spec`` and validate its parameters from ``scenario``.

    Returns ``(table name, factory, keyword arguments, validated Params or None)``.
    The keyword arguments come from ``[strategy.<name>]``; where the factory's
    ``Params`` has a field named after a shared group (``impedance``, ...), the
    shared ``[strategy.<group>]`` values are the base that table overrides.
    """
    resolved = resolve(spec)
    name, factory = resolved.name, resolved.factory
    table = scenario.strategy_tables.get(name, scenario.strategy_tables.get(spec, {}))
    params_cls = getattr(factory, "Params", None)
    if params_cls is None:
        return name, factory, dict(table), None
    if not dataclasses.is_dataclass(params_cls):
        raise StrategyError(
            f"strategy {name!r}: its Params is not a dataclass; write @dataclass(frozen=True) class Params: "
            "kp: float = param(2e-5, low=0.0, ...) (fuzzy_foaic.control.param)"
        )
    hints = typing.get_type_hints(params_cls)
    merged: dict[str, Any] = {}
    for f in dataclasses.fields(params_cls):
        shared = getattr(scenario.strategy, f.name, None) if f.name in GROUP_NAMES else None
        if shared is not None and isinstance(shared, hints[f.name]):
            group_table = table.get(f.name, {})
            if not isinstance(group_table, Mapping):
                raise ScenarioError(f"strategy.{name}.{f.name}: expected a table")
            merged[f.name] = {**dataclasses.asdict(shared), **group_table}
    for key, value in table.items():
        if key not in merged:
            merged[key] = value
    try:
        params = build_params(params_cls, merged, f"strategy.{name}")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return name, factory, params_kwargs(params), params


def params_kwargs(params: Any) -> dict:
    """The keyword arguments of a factory with ``Params`` from its validated ``params``."""
    return {f.name: getattr(params, f.name) for f in dataclasses.fields(params) if f.init}


def planned_strategy(run: Any) -> tuple[str, Any, dict, Any]:
    """:func:`strategy_kwargs` of a :class:`~fuzzy_foaic.bench.records.RunSpec`: from the
    ``Params`` its plan validated (``run.params``), not validated again, else from its scenario."""
    if run.params is None:
        return strategy_kwargs(run.strategy, run.scenario)
    resolved = resolve(run.strategy)
    params_cls = getattr(resolved.factory, "Params", None)
    if params_cls is None or type(run.params) is not params_cls:
        raise ScenarioError(
            f"RunSpec.params: a {type(run.params).__name__}, not the Params of strategy {resolved.name!r} "
            f"({getattr(params_cls, '__name__', 'none')}); leave it None to take them from the scenario"
        )
    return resolved.name, resolved.factory, params_kwargs(run.params), run.params


def build_strategy(spec: str, scenario: Scenario) -> BuiltStrategy:
    """The strategy ``spec`` names, built with the scenario's period and parameters."""
    name, factory, kwargs, params = strategy_kwargs(spec, scenario)
    return construct(name, factory, kwargs, params, scenario.timing.period_s)


def construct(name: str, factory: Any, kwargs: dict, params: Any, period_s: float) -> BuiltStrategy:
    """``factory(period_s, **kwargs)``, checked: a :class:`ScenarioError` when a factory without
    ``Params`` does not take the table's keys, a :class:`StrategyError` when the object made has no
    ``step()`` and ``reset()``; whatever the factory raises goes on."""
    try:
        if params is not None and isinstance(factory, BuiltinLaw):  # its validated Params, not rebuilt
            strategy = factory.from_params(params, period_s)
        else:
            strategy = factory(period_s, **kwargs)
    except TypeError as exc:
        if params is None and kwargs:
            raise ScenarioError(f"strategy.{name}: the factory does not take these parameters ({exc})") from None
        raise
    if not callable(getattr(strategy, "step", None)) or not callable(getattr(strategy, "reset", None)):
        raise StrategyError(f"strategy {name!r}: {factory!r} made {strategy!r}, which has no step() and reset()")
    used = getattr(strategy, "params", None)
    if used is None or not dataclasses.is_dataclass(used):
        used = params
    parameters = dataclasses.asdict(used) if used is not None else dict(kwargs)
    return BuiltStrategy(strategy, name, parameters)


def check_factory_takes(name: str, factory: Any, kwargs: dict, params: Any, period_s: float) -> None:
    """Before any run: a factory without ``Params`` must accept its table's keys (as keyword
    arguments after the period), else a :class:`ScenarioError` (the one :func:`build_strategy`
    would raise in the run). Nothing is built; a factory whose signature cannot be read passes."""
    if params is not None or not kwargs:
        return
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):
        return
    try:
        signature.bind(period_s, **kwargs)
    except TypeError as exc:
        raise ScenarioError(f"strategy.{name}: the factory does not take these parameters ({exc})") from None


def check_strategy_tables(scenario: Scenario, running: Iterable[str] = (), import_plugins: bool = False) -> None:
    """Before any run: every ``[strategy.<name>]`` table of ``scenario`` must belong to a strategy.

    ``running``: the specs of the strategies run on ``scenario``; their tables (by spec or by
    table name) are validated with their runs (:func:`strategy_kwargs`). Any other table must name a
    built-in, whose table is validated as :func:`strategy_kwargs` would (so a bad key is
    reported even when that built-in does not run), or an available strategy
    (:func:`~fuzzy_foaic.control.registry.available`: registered ones and installed plug-ins,
    not imported); else a :class:`ScenarioError` (a misspelled table would silently do nothing).
    The shared groups (``[strategy.impedance]``, ...) are not in ``strategy_tables``.
    With ``import_plugins`` (the Gymnasium environment, where no table's strategy may run), an
    installed plug-in's table is validated against its ``Params`` too, as a run would.
    """
    tables = scenario.strategy_tables
    if not tables:
        return
    running = {name for spec in running for name in (spec, resolve(spec).name)}
    builtins = builtin_names()
    known: list[str] | None = None
    for key in tables:
        if key in running or key in GROUP_NAMES or ":" in key:  # a module:attr plug-in's table: not imported
            continue
        if key in builtins:
            strategy_kwargs(key, scenario)
            continue
        if known is None:
            known = available()
        if key in known:
            if import_plugins:
                strategy_kwargs(key, scenario)
            continue
        names = [*known, *(r for r in running if r not in known and ":" not in r)]
        close = difflib.get_close_matches(key, [*names, *GROUP_NAMES], n=1, cutoff=0.6)
        hint = (
            f"; did you mean {close[0]}?"
            if close
            else '; a module:attr plug-in not run here takes its table as [strategy."module:attr"]'
        )
        raise ScenarioError(
            f"strategy.{key}: no such strategy (available: {', '.join(names)}; "
            f"or a group: {', '.join(GROUP_NAMES)}){hint}"
        )


def _source(resolved: Any) -> str:
    """Where a resolved strategy comes from, in a few words (for a clash of names)."""
    if resolved.source == "builtin":
        return f"the built-in {resolved.spec}" if resolved.spec in builtin_names() else f"{resolved.spec} (registered)"
    if resolved.source.startswith("entry-point"):
        return f"the entry point {resolved.spec} of {resolved.source.split(' ', 1)[1]}"
    module = sys.modules.get(getattr(resolved.factory, "__module__", None) or resolved.spec.partition(":")[0])
    file = getattr(module, "__file__", None)
    return f"{resolved.spec} ({file})" if file else resolved.spec


def distinct_strategies(specs: Iterable[str], option: str = "--strategy") -> list[str]:
    """The table names of ``specs`` (each resolved), refusing before any run a plug-in that takes a
    built-in's name and two strategies of one name (a :class:`StrategyError` naming both sources):
    a name is one controller, its ``[strategy.<name>]`` table, its ``--set`` keys and its rows.
    A spec given twice counts once."""
    builtins = builtin_names()
    seen: dict[str, Any] = {}
    names: list[str] = []
    for spec in dict.fromkeys(specs):
        r = resolve(spec)
        other = seen.get(r.name)
        if other is None and r.name in builtins and r.source != "builtin":
            other = resolve(r.name)
        if other is not None:
            if other.factory is r.factory:
                raise StrategyError(f"{option}: {other.spec} and {spec} are the same strategy ({r.name!r}); give it once")
            raise StrategyError(
                f"{option}: {_source(other)} and {_source(r)} are both named {r.name!r}; one name is one controller "
                f"(its table [strategy.{r.name}], its --set keys, its rows): "
                + ("give the plug-in another name" if other.source == "builtin" else "rename one of them")
                + " (its factory's name attribute)"
            )
        seen[r.name] = r
        names.append(r.name)
    return names


def check_runs(specs: Iterable[Any]) -> None:
    """Before a run (:func:`~fuzzy_foaic.bench.loop.run`, :func:`~fuzzy_foaic.bench.batch.run_lockstep`):
    what the bench's plan refuses is refused here too, as one :class:`ScenarioError` line. A
    scenario not built by the loader (``dataclasses.replace``) is validated as loading does; every
    ``[strategy.<name>]`` table must belong to a strategy (:func:`check_strategy_tables`: a
    misspelled one would silently do nothing); and each ``RunSpec.overrides`` pair must hold in
    the run's scenario (it is recorded as the run's sweep key, never applied by the run)."""
    running: dict[int, tuple[Scenario, set[str]]] = {}
    for spec in specs:
        sc = validate_scenario(spec.scenario)
        for key, value in spec.overrides:
            found = _lookup(sc, key)
            if found != value:
                shown = "absent" if found is _ABSENT else repr(found)
                raise ScenarioError(
                    f"RunSpec.overrides: {key} = {value!r} is not in the run's scenario ({key} there: {shown}); "
                    "change the scenario (scenario.with_values) and name the key there"
                )
        running.setdefault(id(spec.scenario), (sc, set()))[1].add(spec.strategy)
    for sc, strategies in running.values():
        check_strategy_tables(sc, strategies)


_ABSENT = object()


def _lookup(scenario: Scenario, key: str) -> Any:
    """The value of the dotted ``key`` in ``scenario`` (given in its tables, else its default)."""
    for tables in (scenario.raw, None):
        node: Any = tables if tables is not None else scenario_tables(scenario)
        for part in key.split("."):
            node = node.get(part, _ABSENT) if isinstance(node, Mapping) else _ABSENT
        if node is not _ABSENT:
            return node
    return _ABSENT


# ----------------------------------------------------------------------------- a strategy's faults


class SignalError(StrategyError):
    """What a strategy's ``signals()`` gave cannot be recorded (not a mapping of names to numbers,
    or a name taken by the loop's traces); raised by :meth:`Episode.step` before it changes anything."""


PLUGIN_FAULTS = IMPORT_FAULTS
"""What a strategy's call may raise and fail its own run only: every exception and ``sys.exit()``
(``SystemExit``); the user's SIGINT / SIGTERM (``KeyboardInterrupt``) stop the command."""


class WorkdirChanged(StrategyError):
    """A strategy changed the process's working directory (restored before this is raised)."""


def workdir_of(name: str) -> str | None:
    """The working directory a plug-in's run must keep (:func:`check_workdir`); ``None`` for a
    built-in (they never change it, and skip the check), or where the process has none (removed)."""
    if name in builtin_names():
        return None
    try:
        return os.getcwd()
    except OSError:
        return None


def check_workdir(home: str | None) -> None:
    """After a plug-in's call: if the working directory is no longer ``home``, change it back and
    raise :class:`WorkdirChanged` (its run fails as ``strategy_error: changed the working directory``)."""
    if home is None:
        return
    try:
        now = os.getcwd()
    except OSError:  # moved into a folder since removed
        now = "a removed folder"
    if now != home:
        os.chdir(home)
        raise WorkdirChanged(f"changed the working directory (to {now}; it is {home} again)")


class RunTimeout(StrategyError):
    """A run went past its wall-clock limit (``--run-timeout``): ``strategy_error: timeout``."""


@contextlib.contextmanager
def wall_clock_limit(timeout_s: float | None) -> Iterator[list[bool]]:
    """Raise :class:`RunTimeout` in the block once ``timeout_s`` seconds of wall-clock time have
    passed (``SIGALRM``: also inside a ``step()`` that sleeps); ``None`` for no limit. The block
    sets the yielded flag's ``[0]`` to ``False`` when it is done, so that a late alarm does
    nothing. Only in a process's main thread on POSIX (elsewhere, no limit). Not deterministic:
    where a run stops depends on the machine's speed."""
    armed = [timeout_s is not None]
    if not armed[0] or not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield armed
        return

    def on_alarm(signum, frame):
        if armed[0]:
            armed[0] = False
            raise RunTimeout(f"timeout (the run went past --run-timeout {timeout_s:g} s of wall-clock time)")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        yield armed
    finally:
        armed[0] = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_workdir_quietly(home: str | None) -> None:
    """:func:`check_workdir` where the run fails anyway: the directory restored, nothing raised."""
    try:
        check_workdir(home)
    except WorkdirChanged:
        pass


_MESSAGE_MAX = 300
"""At most this many characters of an exception's message in a ``strategy_error`` stop reason."""


def strategy_error(exc: Exception, when: str) -> str:
    """The ``stop_reason`` of a run whose strategy failed: ``"strategy_error: <type>: <message>
    <when>"`` on one line (the message's whitespace collapsed, cut at :data:`_MESSAGE_MAX`
    characters; the product's own :class:`StrategyError` checks without the type)."""
    text = " ".join(str(exc).split())
    if len(text) > _MESSAGE_MAX:
        text = text[: _MESSAGE_MAX - 3] + "..."
    what = text if isinstance(exc, StrategyError) else f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return f"strategy_error: {what} {when}"


def reraise_if_ours(exc: Exception, name: str) -> None:
    """Re-raise what is not a plug-in's fault: running out of memory, and an exception from a
    built-in strategy other than the interface checks (a bug of this package: a traceback)."""
    if isinstance(exc, MemoryError) or (name in builtin_names() and not isinstance(exc, StrategyError)):
        raise exc


def _short(value: Any) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def checked_signals(signals: Any) -> list[tuple[str, float]]:
    """What a strategy's ``signals()`` gave, as ``(name, value)`` pairs: real numbers (bools
    too) under names that are non-empty strings and none of :data:`~fuzzy_foaic.bench.records.TRACE_NAMES` (nor
    ``force_error``, recorded beside them as ``f_d - f_e``), else a
    :class:`SignalError` (checked before anything is recorded)."""
    if type(signals) is not dict and not isinstance(signals, Mapping):
        raise SignalError(
            f"signals() returned {type(signals).__name__} {_short(signals)}, expected a mapping of names to numbers"
        )
    out = []
    for name, value in signals.items():
        if type(value) is not float:
            if not isinstance(value, (numbers.Real, np.bool_)):
                raise SignalError(f"signals()[{name!r}] = {type(value).__name__} {_short(value)}, expected a number")
            value = float(value)
        if name in TRACE_SET or not isinstance(name, str) or not name:
            raise SignalError(f"signals(): name {name!r} is empty, not a string, or taken by the loop's own traces")
        out.append((name, value))
    return out


def offset_value(u: Any) -> float:
    """``step()``'s return value as the offset [m]: a real number (a Python or NumPy int or
    float, not a bool), else a :class:`StrategyError`."""
    if isinstance(u, numbers.Real) and not isinstance(u, (bool, np.bool_)):
        return float(u)
    raise StrategyError(f"step() returned {type(u).__name__} {_short(u)}, expected a number (the offset u [m])")


def nonfinite_offset(u: float) -> StrategyError:
    """The error of a ``step()`` that returned a non-finite offset ``u`` for finite forces: the
    strategy's fault (``"step() returned nan"``), not the physics' (``diverged``)."""
    return StrategyError(f"step() returned {float(u)!r}")


def finite_offset(u: float, f_obs: float, f_d: float) -> float:
    """``u`` [m], unless it is not finite while both forces given to ``step()`` were: then the
    :func:`nonfinite_offset` error (a non-finite input is the physics' fault, reported ``diverged``)."""
    if not math.isfinite(u) and math.isfinite(f_obs) and math.isfinite(f_d):
        raise nonfinite_offset(u)
    return u
