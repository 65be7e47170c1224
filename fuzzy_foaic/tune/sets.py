"""What a tuning works on: the training and test sets of scenarios, and each strategy's search space.

A set is a list of scenario files, study files (a scenario with ``[study]`` and ``[study.vary]``:
each of its samples is one scenario of the set) or folders (every ``*.toml`` in them, sorted).
A name that is not a path is looked up in ``scenarios/`` (``tuning/train``, ``onedof-sine``).

A strategy's space is :func:`fuzzy_foaic.control.params.search_space` of its ``Params``
restricted to the groups it declares (``factory.groups``; the built-ins declare theirs, a
plug-in's flat ``Params`` is searched whole). A trial's values are applied to a scenario as the
keys ``strategy.<name>.<group>.<key>``, validated like ``--set``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..assets import scenarios_dir
from ..bench.construct import check_strategy_tables, strategy_kwargs
from ..bench.runner import resolve_scenario
from ..control.builtin_laws import BuiltinLaw
from ..control.params import flatten, search_space
from ..control.registry import StrategyError, resolve
from ..scenario import Scenario, ScenarioError, check_input_path, load_scenario, with_override
from ..scenario.schema import extend_tables, read_toml


@dataclass(frozen=True)
class Case:
    """One scenario of a set, with a label unique in the set."""

    label: str
    scenario: Scenario


def load_set(names: list[str], option: str, strategies: list[str], overrides: dict[str, Any] | None = None) -> list[Case]:
    """The scenarios that ``names`` give (see the module docstring), with ``overrides`` (dotted key ->
    value, as ``--set``) applied to each, validated for every strategy."""
    if not names:
        raise ScenarioError(f"{option}: give at least one scenario, study file or folder")
    cases: list[Case] = []
    for name in names:
        path = _locate(name)
        files = sorted(path.glob("*.toml")) if path.is_dir() else [path]
        if path.is_dir() and not files:
            raise ScenarioError(f"{option} {name}: the folder holds no .toml file")
        for f in files:
            cases += _cases_of(f, option, strategies, overrides or {})
    labels = [c.label for c in cases]
    dup = next((x for x in labels if labels.count(x) > 1), None)
    if dup is not None:
        raise ScenarioError(f"{option}: scenario {dup!r} appears twice")
    return cases


def _locate(name: str) -> Path:
    p = check_input_path(name)
    if p.exists():
        return p
    inside = scenarios_dir() / name
    if inside.exists():
        return inside
    return resolve_scenario(name)  # a scenario name, or the missing path (reported on load)


def _cases_of(path: Path, option: str, strategies: list[str], overrides: dict[str, Any]) -> list[Case]:
    if _is_study(path):
        from ..study.sampler import make_samples
        from ..study.spec import load_study

        study = load_study(path, strategies=strategies, overrides=overrides)
        cases = [Case(f"{study.name}[{s.index}]", sc) for s, sc in make_samples(study)]  # a set holds its scenarios
        # every sample has the study's tables (the varied keys change values only): one check
        check_strategy_tables(cases[0].scenario if cases else study.scenario, strategies)
        return cases
    sc = load_scenario(path, overrides)
    if sc.sweep is not None:
        raise ScenarioError(f"{option} {path}: a sweep scenario is not allowed in a tuning set (drop [sweep])")
    for s in strategies:
        strategy_kwargs(s, sc)
    check_strategy_tables(sc, strategies)  # a misspelled [strategy.<name>] table is refused
    return [Case(sc.name, sc)]



def _is_study(path: Path) -> bool:
    try:
        return "study" in extend_tables(path, read_toml(path))  # its own [study], or a study's it extends
    except ScenarioError:
        return False  # load_scenario reports it


@dataclass(frozen=True)
class Dim:
    """One tuned parameter."""

    key: str
    """Its dotted name in the strategy's ``Params`` (``impedance.mass``; a plug-in's ``kp``)."""
    low: float
    high: float
    log: bool
    integer: bool

    def suggest(self, trial) -> Any:
        """The value of an Optuna trial (``suggest_int`` / ``suggest_float``; an enqueued value as given)."""
        if self.integer:
            return trial.suggest_int(self.key, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.key, self.low, self.high, log=self.log)

    def describe(self) -> str:
        return f"[{self.low:g}, {self.high:g}]" + (" log" if self.log else "")


@dataclass(frozen=True)
class Target:
    """A strategy to tune: its space and its default values."""

    spec: str
    """What names it (registry name, entry point or ``module:attr``)."""
    name: str
    """Its table name (``[strategy.<name>]``)."""
    dims: tuple[Dim, ...]
    defaults: dict[str, Any]
    """The values of the tuned parameters in the first training scenario (trial 0)."""
    defaults_agree: bool
    """Every training scenario has those same values."""

    def override_key(self, key: str) -> str:
        return f"strategy.{self.name}.{key}"

    def apply(self, scenario: Scenario, values: dict[str, Any]) -> Scenario:
        """``scenario`` with this strategy's parameters set to ``values`` (validated again)."""
        for key in sorted(values):
            scenario = with_override(scenario, self.override_key(key), values[key])
        strategy_kwargs(self.spec, scenario)
        return scenario


def make_target(spec: str, train: list[Case]) -> Target:
    """The search space of ``spec`` and its defaults on the training set."""
    resolved = resolve(spec)
    factory = resolved.factory
    params_cls = getattr(factory, "Params", None)
    if params_cls is None or not dataclasses.is_dataclass(params_cls):
        raise StrategyError(f"strategy {resolved.name!r}: no Params dataclass, so no declared search space to tune")
    groups = getattr(factory, "groups", None)
    space = search_space(params_cls, tuple(groups) if groups is not None else None)
    if isinstance(factory, BuiltinLaw) and not factory.impedance:
        space.pop("impedance.stiffness", None)  # k_d is used only by the -IC laws (the others set it to 0)
    if not space:
        raise StrategyError(
            f"strategy {resolved.name!r}: its Params declares no search range (param(..., search=(lo, hi)))"
        )
    dims = []
    for key, (lo, hi, scale, kind) in space.items():
        if kind not in (int, float):
            raise StrategyError(f"strategy {resolved.name!r}: {key} has a search range but is not a number")
        dims.append(Dim(key, lo, hi, scale == "log", kind is int))
    per_case = []
    for case in train:
        _, _, _, params = strategy_kwargs(spec, case.scenario)
        flat = flatten(params)
        per_case.append({d.key: flat[d.key] for d in dims})
    defaults = per_case[0]
    for d in dims:
        v = defaults[d.key]
        if not d.low <= v <= d.high:
            raise ScenarioError(
                f"strategy.{resolved.name}.{d.key} = {v!r} (in training scenario {train[0].label!r}) is outside its "
                f"search range {d.describe()}: trial 0 evaluates the defaults, so they must lie inside it"
            )
    agree = all(p == defaults for p in per_case[1:])
    return Target(spec, resolved.name, tuple(dims), defaults, agree)
