"""What the Python API takes, made into what the engines take: scenarios, strategies, values, paths, seeds.

A scenario is a shipped name (``"puma560-sine"``, ``"sweeps/onedof-alpha"``), a path (``str`` or
``os.PathLike``) or a :class:`~fuzzy_foaic.scenario.Scenario`; a strategy a registered name, an
installed plug-in's name, ``"module:attr"``, a class or a factory function; values a mapping of
dotted keys (``{"force.magnitude_n": 12.0}``) and keywords (``duration_s=2.0`` when the field name
is in one table only, else ``force__magnitude_n=12.0``). Errors are one line naming the argument.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import importlib
import multiprocessing
import numbers
import os
import re
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ..bench.lookup import resolve_scenario
from ..bench.pool import START_METHOD_ENV
from ..bench.results import OutputError
from ..control.registry import StrategyError, check_factory, register, resolve
from ..scenario import Scenario, ScenarioError, load_scenario, validate_scenario
from ..scenario.schema import TABLES
from ..study.cli import study_path


class ApiError(ValueError):
    """A bad argument to a function of :mod:`fuzzy_foaic` (one line naming the argument)."""


_FLAG = re.compile(r"(?<![\w-])--([a-z][a-z-]*)")
_RENAMED = {"set": "values", "params": "values"}


@contextlib.contextmanager
def python_words() -> Iterator[None]:
    """Errors of the engines (worded for the command line: ``--strategy X``, ``--samples``) raised
    again with the argument's name (``strategy = X``, ``samples``), the same exception otherwise."""
    try:
        yield
    except (ScenarioError, StrategyError, ApiError, OutputError) as exc:
        if exc.args and isinstance(exc.args[0], str):
            text = re.sub(r"(?<![\w-])--strategy (\S+?):", r"strategy = \1:", exc.args[0])
            text = _FLAG.sub(lambda m: _RENAMED.get(m.group(1), m.group(1).replace("-", "_")), text)
            exc.args = (text, *exc.args[1:])
        raise


def as_path(value: Any, argument: str) -> Path:
    """``value`` (``str`` or ``os.PathLike``) as a :class:`~pathlib.Path`, else an :class:`ApiError`."""
    if isinstance(value, (str, os.PathLike)):
        path = Path(os.fspath(value))
        if str(path):
            return path
    raise ApiError(f"{argument} = {value!r}: expected a path (str or os.PathLike)")


def out_folder(value: Any, argument: str = "out") -> Path:
    """The output folder ``value``, created with its parents where missing (absolute); a file in
    its place is an :class:`ApiError`."""
    path = as_path(value, argument).absolute()
    if path.exists() and not path.is_dir():
        raise ApiError(f"{argument} = {str(path)!r}: a file, where a folder is to be written")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ApiError(f"{argument} = {str(path)!r}: cannot create the folder ({exc.strerror or exc})") from None
    return path


def as_int(value: Any, argument: str, low: int = 0, high: int = 2**32 - 1) -> int:
    """A whole number in ``[low, high]`` (Python or NumPy), else an :class:`ApiError`."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool) and type(value).__name__ != "bool_":
        if low <= int(value) <= high:
            return int(value)
    raise ApiError(f"{argument} = {value!r}: expected a whole number in [{low}, {high}]")


def as_scenario(value: Any, argument: str = "scenario") -> Scenario:
    """A validated scenario from a shipped name, a path or a :class:`Scenario`."""
    if isinstance(value, Scenario):
        return validate_scenario(value)
    path = as_path(value, argument)
    with _named(argument):
        return load_scenario(resolve_scenario(str(path)))


def as_study_path(value: Any, argument: str = "study") -> Path:
    """A study file from a shipped study's name (``"puma560-uncertainty"``) or a path."""
    return study_path(str(as_path(value, argument)))


@contextlib.contextmanager
def _named(argument: str) -> Iterator[None]:
    try:
        yield
    except ScenarioError as exc:
        raise ScenarioError(f"{argument}: {exc}") from None


_FIELDS: dict[str, list[str]] = {}
for _table, _cls in TABLES.items():
    for _f in dataclasses.fields(_cls):
        _FIELDS.setdefault(_f.name, []).append(f"{_table}.{_f.name}")


def dotted_values(values: Mapping[str, Any] | None, keywords: Mapping[str, Any]) -> dict[str, Any]:
    """One mapping of dotted keys: ``values`` as given, then each keyword: ``table__key`` as
    ``table.key``, a field name of one table only (``duration_s``) as that table's key."""
    out: dict[str, Any] = {}
    if values is not None:
        if not isinstance(values, Mapping):
            raise ApiError(f"values = {values!r}: expected a mapping of dotted keys, e.g. {{'force.magnitude_n': 12.0}}")
        out.update(values)
    for key, value in keywords.items():
        if "__" in key:
            out[key.replace("__", ".")] = value
            continue
        where = _FIELDS.get(key, [])
        if len(where) != 1:
            known = "no scenario table has it" if not where else f"it is in {', '.join(where)}"
            raise ApiError(f"{key}={value!r}: not one scenario key ({known}); give a dotted key in values=, e.g. "
                           "values={'timing.duration_s': 2.0}, or table__key=...")
        out[where[0]] = value
    return out


def with_values(scenario: Scenario, values: dict[str, Any], argument: str = "values") -> Scenario:
    """``scenario.with_values(values)`` (the scenario unchanged without values), errors naming ``argument``."""
    if not values:
        return scenario
    try:
        return scenario.with_values(values)
    except ScenarioError as exc:
        raise ScenarioError(f"{argument}: {exc}") from None


def strategy_spec(value: Any, argument: str = "strategy") -> str:
    """What the engines name a strategy by: a string as it is (checked now), a class or factory
    as ``module:qualname`` where that import finds it again (so every worker does), else
    registered under its name in this process (the ``fork`` start method's workers have it)."""
    if isinstance(value, str):
        with python_words():
            resolve(value)
        return value
    try:
        check_factory(value, argument)
    except StrategyError as exc:
        raise ApiError(str(exc)) from None
    module, qualname = getattr(value, "__module__", None), getattr(value, "__qualname__", "")
    if module and qualname and "<" not in qualname:
        try:
            found: Any = importlib.import_module(module)
            for part in qualname.split("."):
                found = getattr(found, part)
        except (ImportError, AttributeError):
            found = None
        if found is value:
            return f"{module}:{qualname}"
    return getattr(register(value, replace=True), "name", None) or value.__name__


def strategy_specs(value: Any, argument: str = "strategies") -> list[str] | None:
    """One strategy or a list of them as specs (:func:`strategy_spec`); ``None`` as ``None``."""
    if value is None:
        return None
    items = value if isinstance(value, (list, tuple)) else [value]
    return [strategy_spec(v, f"{argument}[{i}]" if len(items) > 1 else argument) for i, v in enumerate(items)]


def check_main_guard(function: str, jobs: int) -> None:
    """Before worker processes start: a script run under the ``spawn`` (or ``forkserver``) start
    method is imported again by every worker, so its calls must sit under
    ``if __name__ == "__main__":``; without that guard an :class:`ApiError` says so (and one is
    raised in the worker too, where a script without it calls this function again)."""
    main = sys.modules.get("__main__")
    if getattr(main, "__name__", "") == "__mp_main__":
        raise ApiError(f"{function}(): called while a worker process imports the script; put the script's calls "
                       'under if __name__ == "__main__":')
    if jobs <= 1:
        return
    methods = multiprocessing.get_all_start_methods()
    method = os.environ.get(START_METHOD_ENV) or ("fork" if "fork" in methods else "spawn")
    file = getattr(main, "__file__", None)
    if method == "fork" or not file or not str(file).endswith(".py"):
        return
    try:
        tree = ast.parse(Path(file).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return
    if not any(isinstance(node, ast.If) and _is_main_test(node.test) for node in tree.body):
        raise ApiError(
            f"{function}(jobs={jobs}): the {method!r} start method imports {file} again in every worker; put the "
            'script\'s calls under if __name__ == "__main__": (or use jobs=1)'
        )


def _is_main_test(test: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either side)."""
    if not isinstance(test, ast.Compare) or len(test.ops) != 1 or not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, *test.comparators]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    consts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and consts == ["__main__"]
