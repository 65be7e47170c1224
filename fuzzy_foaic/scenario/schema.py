"""Scenario validation: merged TOML tables into a checked :class:`Scenario`; re-exports the package's names.

A scenario file has the tables ``[scenario]`` (name, description, seed,
optional ``extends``), ``[timing]``, ``[surface]``, ``[force]``, ``[plant]``,
``[sensor]``, ``[path]`` (arms) and ``[strategy.impedance]``, ``[strategy.fractional]``,
``[strategy.adaptive]``, ``[strategy.fuzzy]``, ``[strategy.pre_pid]``, plus an
optional ``[sweep]``. ``extends = "other.toml"`` (a path relative to the file, else a shipped scenario's
name as ``run`` takes it: ``extends = "puma560-sine"``) starts
from that scenario and overrides only the keys given. Every error is one
:class:`ScenarioError` line naming the key and what is allowed.

Every size and time is bounded (the constants of :mod:`.bounds`: file
size, ``extends`` depth, nesting, string and array lengths, the physics step, the
physics steps and control periods of a run), and so is the desired force
(below ``plant.force_limit_n``). ``scenario.name`` names files, so it is a plain
file name (no separator, no ``..``).

This module builds the tables (:func:`load_scenario`, :func:`scenario_from_dict`,
:func:`with_override`); the other jobs have their own modules: :mod:`.bounds` (the limits),
:mod:`.errors` (:class:`ScenarioError`), :mod:`.tables` (the dataclasses), :mod:`.consistency`
(checks across tables), :mod:`.reader` (files, ``extends``, merging, document bounds) and
:mod:`.overrides` (``--set`` and dotted keys). Their names are re-exported here, so
``from fuzzy_foaic.scenario.schema import ...`` reaches them as before.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import typing
from pathlib import Path
from typing import Any

from .._check import check_int, did_you_mean
from ..control.builtin_laws import GROUP_NAMES, GROUPS, StrategyConfig
from ..control.registry import resolve
from .bounds import (
    ARRAY_MAX,
    CONTROL_PERIODS_MAX,
    DESCRIPTION_MAX,
    EXTENDS_DEPTH_MAX,
    FILE_SIZE_MAX,
    INTEGER_MAX,
    KEY_MAX,
    MESSAGE_MAX,
    NAME_MAX,
    NESTING_MAX,
    PHYSICS_DT_MIN_S,
    PHYSICS_STEPS_MAX,
    STRING_MAX,
    SWEEP_VALUES_MAX,
)
from .consistency import check_consistency, desired_force_range
from .errors import ScenarioError, show_key, show_value
from .overrides import parse_override, plain_value, set_dotted, split_key, with_path
from .reader import check_document, copy_tables, deep_copy, extend_tables, extends_chain, read_merged, read_toml
from .tables import (
    FORCE_PROFILES,
    PLANTS,
    ForceParams,
    PathParams,
    PlantParams,
    Scenario,
    SensorParams,
    SurfaceParams,
    SweepParams,
    TimingParams,
)

__all__ = [  # this module's own names and those it re-exports from the modules above
    "ARRAY_MAX",
    "CONTROL_PERIODS_MAX",
    "DESCRIPTION_MAX",
    "EXTENDS_DEPTH_MAX",
    "FILE_SIZE_MAX",
    "FORCE_PROFILES",
    "INTEGER_MAX",
    "KEY_MAX",
    "MESSAGE_MAX",
    "NAME_MAX",
    "NESTING_MAX",
    "PHYSICS_DT_MIN_S",
    "PHYSICS_STEPS_MAX",
    "PLANTS",
    "STRING_MAX",
    "SWEEP_VALUES_MAX",
    "ForceParams",
    "PathParams",
    "PlantParams",
    "Scenario",
    "ScenarioError",
    "SensorParams",
    "SurfaceParams",
    "SweepParams",
    "TimingParams",
    "copy_tables",
    "desired_force_range",
    "extend_tables",
    "extends_chain",
    "load_scenario",
    "parse_override",
    "read_toml",
    "scenario_from_dict",
    "scenario_parameters",
    "scenario_tables",
    "set_dotted",
    "validate_scenario",
    "with_override",
    "with_values",
]


# --------------------------------------------------------------------------- loading

TABLES: dict[str, type] = {
    "timing": TimingParams,
    "surface": SurfaceParams,
    "force": ForceParams,
    "plant": PlantParams,
    "sensor": SensorParams,
    "path": PathParams,
}
_SCENARIO_KEYS = ("name", "description", "seed", "extends")
_NAME_CHARS = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario file; ``overrides`` maps dotted keys to values (``--set``)."""
    path = Path(path)
    raw = read_merged(path, seen=())
    if "study" in raw:  # its own [study], or one it extends
        raise ScenarioError(
            f"{path}: a study file (it has a [study] table, or extends a study): run it with `fuzzy-foaic study {path}`"
        )
    overrides = {key: plain_value(value) for key, value in (overrides or {}).items()}
    for key, value in overrides.items():
        if key == "scenario.extends":
            raise ScenarioError("--set scenario.extends: not allowed (extends is read from the file)")
        check_document(value, key, depth=len(key.split(".")))
        set_dotted(raw, key, value)
    scenario = scenario_from_dict(raw, source=str(path))
    return _checked(dataclasses.replace(scenario, overrides=overrides))


def _checked(scenario: Scenario) -> Scenario:
    """``scenario``, marked as built by the loader (:attr:`Scenario.checked`)."""
    object.__setattr__(scenario, "checked", True)
    return scenario


def scenario_from_dict(raw: dict, source: str = "") -> Scenario:
    """Validate merged TOML tables into a :class:`Scenario`.

    A ``[sweep]`` is checked value by value, rebuilding only the table the swept key is in
    (the time is linear in the number of values). What :func:`scenario_parameters` gives (the
    scenario's name, description and seed at the top, ``strategy_tables`` beside ``strategy``)
    is taken too, so the parameters of a record build its scenario again."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table")
    if "strategy_tables" in raw or "name" in raw:
        raw = _from_parameters(raw)
    check_document(raw, "", 0)
    scenario = _scenario_core({k: v for k, v in raw.items() if k != "sweep"}, source)
    if "sweep" not in raw:
        return _checked(dataclasses.replace(scenario, raw=raw))
    sweep = _build_sweep(raw["sweep"])
    for i, value in enumerate(sweep.values):  # every swept value must give a valid scenario
        try:
            _replace_key(scenario, sweep.parameter, value)
        except ScenarioError as exc:
            raise ScenarioError(f"sweep.values[{i}] = {value!r}: {exc}") from None
    return _checked(dataclasses.replace(scenario, sweep=sweep, raw=raw))


def _from_parameters(params: dict) -> dict:
    """The TOML tables of what :func:`scenario_parameters` gives."""
    raw = plain_value({k: v for k, v in params.items() if k not in ("name", "description", "seed", "strategy_tables")})
    head = {k: params[k] for k in ("name", "description", "seed") if k in params}
    raw["scenario"] = {**head, **raw.get("scenario", {})}
    tables = params.get("strategy_tables", {})
    if not isinstance(tables, dict):
        raise ScenarioError("strategy_tables: expected a table")
    raw["strategy"] = {**raw.get("strategy", {}), **plain_value(tables)}
    if isinstance(raw.get("sweep"), dict) and not raw["sweep"].get("include"):
        raw["sweep"].pop("include", None)
    return raw


def _scenario_core(raw: dict, source: str) -> Scenario:
    """The scenario of ``raw`` without its sweep (``raw`` holds none)."""
    allowed_top = ("scenario", *(TABLES), "strategy", "sweep")
    _reject_unknown("", raw, allowed_top)
    head = raw.get("scenario", {})
    _require_table("scenario", head)
    _reject_unknown("scenario", head, _SCENARIO_KEYS)
    name = head.get("name", Path(source).stem if source else "")
    _expect_type("scenario.name", name, str)
    _check_name(name, "name" not in head)
    description = head.get("description", "")
    _expect_type("scenario.description", description, str)
    if len(description) > DESCRIPTION_MAX or not description.isprintable():
        raise ScenarioError(
            f"scenario.description: expected one line of at most {DESCRIPTION_MAX} printable characters "
            f"(got {len(description)} characters)"
        )
    seed = head.get("seed", 0)
    _expect_type("scenario.seed", seed, int)
    _wrap("scenario.", lambda: check_int("seed", seed, 0, 2**32 - 1))

    tables = {key: _build(cls, raw.get(key, {}), key) for key, cls in TABLES.items()}

    strat_raw = raw.get("strategy", {})
    _require_table("strategy", strat_raw)
    for key, value in strat_raw.items():
        _require_table(f"strategy.{key}", value)
    imp_raw = strat_raw.get("impedance", {})
    if "period_s" in imp_raw:
        raise ScenarioError("strategy.impedance.period_s: not allowed here; set the control period in [timing] period_s")
    parts = {key: _build(cls, strat_raw.get(key, {}), f"strategy.{key}") for key, cls in GROUPS.items()}
    strategy = _wrap("strategy.", lambda: StrategyConfig(**parts))
    strategy_tables = {k: v for k, v in strat_raw.items() if k not in GROUP_NAMES}
    for key in strategy_tables:
        if not all(c.isalnum() or c in "-_:." for c in key):
            raise ScenarioError(f"strategy.{show_key(key)}: not a strategy name (letters, digits, '-', '_')")
    scenario = Scenario(
        name=name,
        description=description,
        seed=seed,
        timing=tables["timing"],
        surface=tables["surface"],
        force=tables["force"],
        plant=tables["plant"],
        sensor=tables["sensor"],
        path=tables["path"],
        strategy=strategy,
        strategy_tables=strategy_tables,
        source=source,
        raw=raw,
    )
    check_consistency(scenario)
    return scenario


def _check_name(name: str, from_file: bool) -> None:
    """``scenario.name`` becomes a file name: letters, digits, ``_ . + -``, no separator, no ``..``."""
    if not name:
        raise ScenarioError("scenario.name: must be a non-empty string")
    if len(name) > NAME_MAX or not _NAME_CHARS.fullmatch(name) or ".." in name:
        where = " (taken from the file name)" if from_file else ""
        raise ScenarioError(
            f"scenario.name = {show_value(name)}{where}: expected at most {NAME_MAX} letters, digits, '_', '.', '+' "
            "or '-', starting with a letter or digit, without '..' (it names files)"
        )


def with_override(scenario: Scenario, key: str, value: Any, *, record: bool = True) -> Scenario:
    """The same scenario with one dotted key changed (validated again), without its sweep.

    Only the table holding ``key`` is rebuilt; the rest is shared with ``scenario``. The key joins
    the scenario's :attr:`~Scenario.overrides` (what the records and captions report), unless
    ``record`` is false (a sweep's variants: their key is the run's own, ``RunSpec.overrides``).
    A scenario not built by the loader (``dataclasses.replace``, :attr:`Scenario.checked`) is
    first validated whole from its tables. NumPy scalars are taken as Python numbers."""
    value = plain_value(value)
    if not scenario.checked:
        scenario = validate_scenario(scenario)
    new = _replace_key(scenario, key, value)
    overrides = {**scenario.overrides, key: value} if record else scenario.overrides
    return _checked(dataclasses.replace(new, overrides=overrides))


def with_values(scenario: Scenario, values: Any) -> Scenario:
    """The same scenario with the dotted keys of ``values`` changed, e.g.
    ``sc.with_values({"force.magnitude_n": 12.0, "timing.duration_s": 2.0})`` (also the method
    ``Scenario.with_values``).

    The one checked way to change a scenario: the keys are applied together and the whole
    scenario is validated as loading a file validates it (every table and the checks across
    tables: the desired force below ``plant.force_limit_n``, ...); a bad key or value is one
    :class:`ScenarioError` line naming it; the keys join :attr:`Scenario.overrides` (so the
    records and the tables' captions say what changed). NumPy scalars and arrays are taken as
    Python numbers and lists. A sweep is kept (and checked)."""
    if not isinstance(values, dict):
        if not hasattr(values, "items"):
            raise ScenarioError(f"values = {show_value(values)}: expected a mapping of dotted keys to values")
        values = dict(values.items())
    values = {key: plain_value(value) for key, value in values.items()}
    raw = copy_tables(scenario.raw) if scenario.checked else scenario_tables(scenario)
    for key, value in values.items():
        if not isinstance(key, str):
            raise ScenarioError(f"values: key {show_value(key)}: expected a dotted key such as force.magnitude_n")
        if key == "scenario.extends":
            raise ScenarioError("scenario.extends: not allowed (extends is read from the file)")
        parts = split_key(key)
        check_document(value, key, depth=len(parts))
        set_dotted(raw, key, value)
    new = scenario_from_dict(raw, source=scenario.source)
    return _checked(dataclasses.replace(new, overrides={**scenario.overrides, **values}))


Scenario.with_values = with_values  # the method form; defined here, where the loader is


def scenario_tables(scenario: Scenario) -> dict:
    """The scenario's values as the merged TOML tables a file gives (every field, defaults
    included): what :func:`scenario_from_dict` builds the same scenario from."""
    raw: dict[str, Any] = {"scenario": {"name": scenario.name, "description": scenario.description, "seed": scenario.seed}}
    for key in TABLES:
        raw[key] = plain_value(dataclasses.asdict(getattr(scenario, key)))
    strategy = {g: plain_value(dataclasses.asdict(getattr(scenario.strategy, g))) for g in GROUPS}
    raw["strategy"] = {**strategy, **deep_copy(scenario.strategy_tables)}
    if scenario.sweep is not None:
        sweep = plain_value(dataclasses.asdict(scenario.sweep))
        if not sweep["include"]:
            del sweep["include"]
        raw["sweep"] = sweep
    return raw


def validate_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` if the loader built it (:attr:`Scenario.checked`), else the same scenario
    rebuilt from its tables and validated as loading does (every table and the checks across
    tables; a :class:`ScenarioError` line naming the key), its overrides kept."""
    if scenario.checked:
        return scenario
    rebuilt = scenario_from_dict(scenario_tables(scenario), source=scenario.source)
    return _checked(dataclasses.replace(rebuilt, overrides=dict(scenario.overrides)))


def _replace_key(sc: Scenario, key: str, value: Any) -> Scenario:
    parts = split_key(key)
    check_document(value, key, len(parts))
    base = {k: v for k, v in sc.raw.items() if k != "sweep"}
    raw = with_path(base, parts, value, key)
    top = parts[0]
    if top in TABLES and len(parts) == 2:
        new = dataclasses.replace(sc, **{top: _build(TABLES[top], raw[top], top)}, raw=raw, sweep=None)
    elif top == "strategy" and len(parts) == 3 and parts[1] in GROUPS:
        group = _build(GROUPS[parts[1]], raw[top][parts[1]], f"strategy.{parts[1]}")
        config = _wrap("strategy.", lambda: dataclasses.replace(sc.strategy, **{parts[1]: group}))
        new = dataclasses.replace(sc, strategy=config, raw=raw, sweep=None)
    else:
        return dataclasses.replace(_scenario_core(raw, sc.source), overrides=sc.overrides)
    check_consistency(new)
    return new


def scenario_parameters(scenario: Scenario) -> dict:
    """Every field of the scenario's tables, defaults included, as plain TOML-like values."""
    out = {"name": scenario.name, "description": scenario.description, "seed": scenario.seed}
    for key in (*TABLES, "strategy"):
        out[key] = dataclasses.asdict(getattr(scenario, key))
    out["strategy_tables"] = deep_copy(scenario.strategy_tables)
    if scenario.sweep is not None:
        out["sweep"] = dataclasses.asdict(scenario.sweep)
    return out


def _require_table(path: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: expected a table, got {type(value).__name__}")


def _reject_unknown(path: str, table: dict, allowed: tuple[str, ...]) -> None:
    for key in table:
        if key not in allowed:
            where = f"{path}.{show_key(key)}" if path else show_key(key)
            raise ScenarioError(f"{where}: unknown key; allowed: {', '.join(allowed)}{did_you_mean(key, allowed)}")


def _expect_type(path: str, value: Any, kind: type) -> None:
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) <= 1e308
        label = "a number"
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        label = "an integer"
    elif kind is bool:
        ok = isinstance(value, bool)
        label = "true or false"
    else:
        ok = isinstance(value, kind)
        label = "a string" if kind is str else kind.__name__
    if not ok:
        raise ScenarioError(f"{path} = {show_value(value)}: expected {label}")


def _wrap(prefix: str, fn):
    try:
        return fn()
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{prefix}{exc}") from None


@functools.cache
def _hints(cls: type) -> tuple[dict, tuple[str, ...]]:
    return typing.get_type_hints(cls), tuple(f.name for f in dataclasses.fields(cls))


def _build(cls: type, table: Any, path: str):
    _require_table(path, table)
    hints, fields = _hints(cls)
    _reject_unknown(path, table, fields)
    kwargs = {}
    for key, value in table.items():
        kind = hints[key]
        _expect_type(f"{path}.{key}", value, kind if kind in (float, int, bool, str) else object)
        kwargs[key] = float(value) if kind is float else value
    return _wrap(f"{path}.", lambda: cls(**kwargs))


def _build_sweep(table: Any) -> SweepParams:
    _require_table("sweep", table)
    _reject_unknown("sweep", table, ("strategy", "parameter", "values", "include"))
    for key in ("strategy", "parameter", "values"):
        if key not in table:
            raise ScenarioError(f"sweep.{key}: required")
    _expect_type("sweep.strategy", table["strategy"], str)
    _expect_type("sweep.parameter", table["parameter"], str)
    split_key(table["parameter"], f"sweep.parameter = {show_value(table['parameter'])}")
    _wrap("sweep.", lambda: resolve(table["strategy"]))
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise ScenarioError("sweep.values: expected a non-empty list of numbers")
    if len(values) > SWEEP_VALUES_MAX:
        raise ScenarioError(f"sweep.values: {len(values)} values; allowed: at most {SWEEP_VALUES_MAX}")
    for i, v in enumerate(values):
        _expect_type(f"sweep.values[{i}]", v, float)
    include = table.get("include", [])
    if not isinstance(include, list):
        raise ScenarioError("sweep.include: expected a list of strategy names")
    for s in include:
        _expect_type("sweep.include[]", s, str)
        _wrap("sweep.include: ", lambda s=s: resolve(s))
    return SweepParams(table["strategy"], table["parameter"], tuple(float(v) for v in values), tuple(include))
