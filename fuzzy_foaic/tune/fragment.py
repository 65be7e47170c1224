"""Tuned parameters as a scenario fragment: ``DIR/<strategy>.toml`` holding ``[strategy.<name>...]``
tables only, and the ``--params FILE`` option of ``run``/``bench`` that applies one.

``--params FILE`` is the same as one ``--set strategy.<name>.<group>.<key>=VALUE`` per value of the
file (validated the same way, at plan time); a later ``--set`` or ``--params`` wins. The tables
can also be pasted into a scenario file.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path
from typing import Any

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_value(v: Any) -> str:
    """A TOML literal for a number, boolean or string."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{v!r} cannot be written to TOML here")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    raise ValueError(f"{v!r}: not a TOML scalar")


def _key(part: str) -> str:
    return part if _BARE.match(part) else json.dumps(part)


def fragment_text(name: str, values: dict[str, Any], header: list[str]) -> str:
    """The fragment of strategy ``name`` with ``values`` (``{"group.key": value}`` or ``{"key": value}``)."""
    tables: dict[tuple[str, ...], dict[str, Any]] = {}
    for dotted in sorted(values):
        *group, key = dotted.split(".")
        tables.setdefault(("strategy", name, *group), {})[key] = values[dotted]
    lines = [f"# {h}" if h else "#" for h in header]
    for path, table in tables.items():
        lines.append("")
        lines.append("[" + ".".join(_key(p) for p in path) + "]")
        lines += [f"{_key(k)} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _flatten(table: dict, prefix: str) -> list[tuple[str, Any]]:
    out = []
    for k, v in table.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def params_as_sets(text: str) -> list[str]:
    """Read a fragment file into ``KEY=VALUE`` strings (the form of ``--set``); argparse ``type``."""
    from ..scenario import ScenarioError
    from ..scenario.schema import read_toml

    try:
        data = read_toml(Path(text))  # the scenario reader: its bounds and messages, a byte-order mark allowed
    except ScenarioError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("scenario file", "file")) from None
    other = [k for k in data if k != "strategy"]
    if other or not isinstance(data.get("strategy"), dict):
        raise argparse.ArgumentTypeError(
            f"{text}: expected only [strategy...] tables (a file written by fuzzy-foaic tune), found {other or 'none'}"
        )
    sets = []
    for key, value in _flatten(data["strategy"], "strategy."):
        try:
            sets.append(f"{key}={toml_value(value)}")
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text}: {key}: {exc}") from None
    return sets


def add_params_option(parser: argparse.ArgumentParser) -> None:
    """``--params FILE`` (repeatable): the values of a tuned-parameters file, as ``--set`` s."""
    parser.add_argument(
        "--params", dest="set", action="extend", type=params_as_sets, metavar="FILE",
        help="apply a parameters file written by `fuzzy-foaic tune` (DIR/<strategy>.toml), as --set values",
    )
