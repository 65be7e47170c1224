"""Finding a strategy factory by name: built-ins, installed plug-ins, ``module:attr``.

Looked up in this order:

1. the built-in registry (the six laws of the paper, and anything passed to
   :func:`register` in this process);
2. the entry-point group ``fuzzy_foaic.strategies`` of installed packages
   (``[project.entry-points."fuzzy_foaic.strategies"] pi = "my_pkg:PIForce"``);
3. ``module:attr``: any importable module (the current directory is put on
   the path), e.g. ``--strategy mymodule:MyController``.

The name shown in tables (and the key of its ``[strategy.<name>]`` table) is
the factory's ``name`` attribute, else the entry-point name or ``attr``.
Worker processes resolve the same names again, so plug-ins reach them under
any multiprocessing start method.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
import inspect
import os
import sys
from dataclasses import dataclass
from typing import Any

from .._check import did_you_mean
from .builtin_laws import BUILTINS, GROUP_NAMES
from .interface import StrategyFactory

ENTRY_POINT_GROUP = "fuzzy_foaic.strategies"

class StrategyError(ValueError):
    """A strategy that cannot be found or built as asked (a bad input: reported in one line)."""


class StrategyNotFound(StrategyError):
    """A strategy name that none of the three look-ups knows."""


class StrategyImportError(StrategyNotFound):
    """A ``module:attr`` (or entry point) whose module cannot be imported: it raised, has a syntax
    error, exited (``sys.exit``) at import, or is no module name (a path). ``original`` is the
    module's own exception (its traceback is the CLI's ``--debug`` output)."""

    def __init__(self, spec: str, module: str, original: BaseException) -> None:
        what = " ".join(str(original).split()) or "(no message)"
        if len(what) > 300:
            what = what[:297] + "..."
        super().__init__(f"--strategy {spec}: cannot import {module}: {type(original).__name__}: {what}")
        self.original = original


IMPORT_FAULTS = (Exception, SystemExit)
"""What a plug-in's import (or its code) may raise and still be the plug-in's fault, not the
command's end: every exception, and ``sys.exit()``; not the user's own interrupt."""


@dataclass(frozen=True)
class Resolved:
    """A factory found by name."""

    name: str
    """The table name (``factory.name``, else the entry-point name or ``attr``)."""
    factory: StrategyFactory
    source: str
    """``builtin``, ``registered`` (added with :func:`register`), ``entry-point <dist>`` or ``module:attr``."""
    spec: str
    """What was asked for (a name or ``module:attr``): workers resolve it again."""


_BUILTINS: dict[str, StrategyFactory] = {b.name: b for b in BUILTINS}
_REGISTRY: dict[str, StrategyFactory] = dict(_BUILTINS)


def register(factory: StrategyFactory, name: str | None = None, *, replace: bool = False) -> StrategyFactory:
    """Add ``factory`` (a class or function called as ``factory(period_s, **params)``) to this
    process's registry under ``name`` (default ``factory.name``, else its ``__name__``); returns it.

    Registering the same factory again is a no-op, and so is a class defined again from the same
    code (a notebook cell run twice); a different factory under a taken name is refused, the
    message naming both sources, unless ``replace`` is true. A built-in's name is never taken.
    An instance (an object with ``step()`` made from a class) is refused with a line saying to
    pass the class. Only for factories defined in code that every worker imports (under the
    ``fork`` start method, any); installed packages should use the entry point instead.
    """
    check_factory(factory, "factory")
    key = name or getattr(factory, "name", None) or getattr(factory, "__name__", "")
    _check_name(key)
    old = _REGISTRY.get(key)
    if old is not None and key in builtin_names():
        raise StrategyError(f"strategy name {key!r} is a built-in's ({describe(old)}); register it under another name")
    if old is not None and old is not factory and not replace and not _same_code(old, factory):
        raise StrategyError(
            f"strategy {key!r} is registered already, from {describe(old)}; this one is from {describe(factory)}: "
            "give it another name, or register(..., replace=True)"
        )
    _REGISTRY[key] = factory
    return factory


def check_factory(factory: Any, what: str = "strategy") -> None:
    """A :class:`StrategyError` line unless ``factory`` is callable as a factory: an instance of a
    strategy (something with ``step()``, not a class) or any other object is refused."""
    if isinstance(factory, type) or (callable(factory) and not callable(getattr(factory, "step", None))):
        return
    kind = type(factory).__name__
    if callable(getattr(factory, "step", None)):
        raise StrategyError(
            f"{what} = {_short(factory)}: an instance of {kind}; pass the class itself ({kind}, "
            f"not {kind}(...)), or a function period_s -> strategy"
        )
    raise StrategyError(
        f"{what} = {_short(factory)}: a {kind}, not a strategy; pass a name, 'module:attr', a class or a factory function"
    )


def _short(value: Any) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def describe(factory: Any) -> str:
    """Where ``factory`` is defined, for messages: ``module:qualname (file:line)``."""
    module = getattr(factory, "__module__", "?")
    where = f"{module}:{getattr(factory, '__qualname__', getattr(factory, '__name__', '?'))}"
    try:
        file = inspect.getsourcefile(factory)
        line = inspect.getsourcelines(factory)[1]
    except (TypeError, OSError):
        return where
    return f"{where} ({file}:{line})"


def _same_code(a: Any, b: Any) -> bool:
    """The same class or function defined again from the same code (a re-run notebook cell)."""
    if (getattr(a, "__module__", None), getattr(a, "__qualname__", None)) != (
        getattr(b, "__module__", None),
        getattr(b, "__qualname__", None),
    ):
        return False
    try:
        return inspect.getsource(a) == inspect.getsource(b)
    except (TypeError, OSError):
        return False


def builtin_names() -> list[str]:
    """The six laws of the paper, in its order."""
    return [b.name for b in BUILTINS]


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Registered names, then installed plug-ins' (without importing them)."""
    names = list(_REGISTRY)
    names += [n for n in sorted(_entry_points()) if n not in _REGISTRY]
    return names


def resolve(spec: str) -> Resolved:
    """The factory that ``spec`` names (see the module docstring); :class:`StrategyNotFound` if none."""
    if not isinstance(spec, str) or not spec:
        raise StrategyNotFound(f"strategy = {spec!r}: expected a name or module:attr")
    if spec in _REGISTRY:
        factory = _REGISTRY[spec]
        source = "builtin" if _BUILTINS.get(spec) is factory else "registered"
        return Resolved(getattr(factory, "name", spec), factory, source, spec)
    eps = _entry_points()
    if spec in eps:
        ep = eps[spec]
        try:
            factory = ep.load()
        except IMPORT_FAULTS as exc:  # a broken plug-in is the user's input, reported in one line
            raise StrategyImportError(spec, ep.value.partition(":")[0], exc) from None
        dist = ep.dist.name if ep.dist is not None else "?"
        return _named(factory, spec, f"entry-point {dist}", spec)
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        factory = _import_attr(spec, module_name, attr)
        return _named(factory, attr, "module:attr", spec)
    names = available()
    raise StrategyNotFound(
        f"strategy = {spec!r} is not known: choose one of {', '.join(names)}, an installed plug-in, or "
        f"module:attr{did_you_mean(spec, names)}"
    )


def _named(factory: Any, fallback: str, source: str, spec: str) -> Resolved:
    if not callable(factory):
        raise StrategyNotFound(f"strategy = {spec!r}: {factory!r} is not callable (expected a class or function)")
    name = getattr(factory, "name", None)
    name = name if isinstance(name, str) and name else fallback
    _check_name(name)
    return Resolved(name, factory, source, spec)


def _import_attr(spec: str, module_name: str, attr: str) -> Any:
    if not module_name or not attr:
        raise StrategyNotFound(f"strategy = {spec!r}: expected module:attr, e.g. mymodule:MyController")
    if not all(part.isidentifier() for part in module_name.split(".")):
        reason = ValueError("not a module name (dotted Python identifiers, not a path)")
        raise StrategyImportError(spec, module_name, reason)
    cwd = os.getcwd()
    if cwd not in sys.path:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(module_name)
    except IMPORT_FAULTS as exc:  # raised, a syntax error, sys.exit() at import: one line, not the command's end
        raise StrategyImportError(spec, module_name, exc) from None
    obj: Any = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise StrategyNotFound(f"strategy = {spec!r}: module {module_name!r} has no {attr!r}") from None
    return obj


def _check_name(name: str) -> None:
    ok = isinstance(name, str) and name and all(c.isalnum() or c in "-_" for c in name)
    if not ok:
        raise StrategyError(f"strategy name {name!r}: use letters, digits, '-' and '_' only")
    if name in GROUP_NAMES:
        raise StrategyError(f"strategy name {name!r} is a parameter group name ({', '.join(GROUP_NAMES)})")


def provenance(spec: str) -> dict[str, Any]:
    """Where the strategy ``spec`` comes from, for the run records: ``{"source", "distribution",
    "version"}`` (a built-in: this package; an entry point: its distribution), and for
    ``module:attr`` the distribution that holds the module when one does, else ``module``,
    ``file`` and the file's ``sha256`` (a script of one's own has no version). A factory added
    with :func:`register` is found the same way (``source: "registered"``); where it has no file
    (a notebook), ``code_sha256`` is the hash of its source code."""
    resolved = resolve(spec)
    factory = resolved.factory
    if resolved.source == "builtin":
        return {"source": "builtin", "distribution": "fuzzy_foaic", "version": _version("fuzzy_foaic")}
    if resolved.source.startswith("entry-point"):
        dist = resolved.source.split(" ", 1)[1]
        return {"source": "entry-point", "distribution": dist, "version": _version(dist)}
    source = "registered" if resolved.source == "registered" else "module:attr"
    module_name = getattr(factory, "__module__", None) or spec.partition(":")[0]
    top = module_name.split(".")[0]
    dists = _module_distributions().get(top, []) if top != "__main__" else []
    if dists:
        return {"source": source, "spec": spec, "distribution": dists[0], "version": _version(dists[0])}
    module = sys.modules.get(module_name)
    file = getattr(module, "__file__", None)
    digest = None
    if file:
        try:
            with open(file, "rb") as fh:
                digest = hashlib.sha256(fh.read()).hexdigest()
        except OSError:
            digest = None
    out = {"source": source, "spec": spec, "module": module_name, "file": file, "sha256": digest}
    if digest is None:  # no file (a notebook, an interactive session): the hash of the class's own code
        try:
            out["code_sha256"] = hashlib.sha256(inspect.getsource(factory).encode()).hexdigest()
        except (TypeError, OSError):
            pass
    return out


@functools.cache
def _module_distributions() -> dict[str, list[str]]:
    """Top-level module to the installed distributions that hold it (scanned once a process)."""
    return importlib.metadata.packages_distributions()


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None
