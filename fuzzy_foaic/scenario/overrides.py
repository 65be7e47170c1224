"""Scenario overrides: ``--set KEY=VALUE`` parsing and the dotted keys it names (split, set in tables)."""

from __future__ import annotations

import tomllib
from typing import Any

from .bounds import KEY_MAX, NESTING_MAX
from .errors import ScenarioError, show_key, show_value


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from the command line; the value is read as TOML (numbers, strings, booleans)."""
    if "=" not in text:
        raise ScenarioError(f"--set {show_value(text)}: expected KEY=VALUE, e.g. force.profile=\"sine\"")
    key, value = text.split("=", 1)
    key = key.strip()
    split_key(key, f"--set {show_value(key)}")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except RecursionError:
        raise ScenarioError(f"--set {key}: the value is nested deeper than {NESTING_MAX} levels") from None
    except (tomllib.TOMLDecodeError, ValueError):
        parsed = value.strip()  # a bare word: take it as a string
    return key, parsed


def split_key(key: str, where: str | None = None) -> list[str]:
    parts = key.split(".")
    if len(parts) < 2 or not all(parts) or len(parts) > NESTING_MAX or any(len(p) > KEY_MAX for p in parts):
        raise ScenarioError(
            f"{where or show_key(key)}: expected a dotted key such as force.profile or strategy.fractional.alpha"
        )
    return parts


def set_dotted(raw: dict, key: str, value: Any) -> None:
    """Set the dotted ``key`` (``force.profile``) of the merged tables ``raw`` to ``value``."""
    parts = split_key(key)
    node = raw
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{show_key(key)}: {show_key(part)} is not a table")
    node[parts[-1]] = value


def with_path(raw: dict, parts: list[str], value: Any, key: str) -> dict:
    """A copy of ``raw`` with ``parts`` set to ``value``: only the tables on the path are copied."""
    out = dict(raw)
    node = out
    for part in parts[:-1]:
        child = node.get(part, {})
        if not isinstance(child, dict):
            raise ScenarioError(f"{show_key(key)}: {show_key(part)} is not a table")
        node[part] = child = dict(child)
        node = child
    node[parts[-1]] = value
    return out



def plain_value(value: Any) -> Any:
    """``value`` as a TOML-like Python value: a NumPy scalar as the Python number it holds
    (``numpy.int64(3)`` as ``3``, ``numpy.bool_`` as a bool), a NumPy array or a tuple as a list,
    the items of lists and tables likewise; anything else as it is."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    if isinstance(value, dict):
        return {k: plain_value(v) for k, v in value.items()}
    return value
