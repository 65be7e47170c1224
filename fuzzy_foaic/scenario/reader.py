"""Scenario files: reading TOML within the document bounds, ``extends`` chains and merging tables."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from ..assets import scenarios_dir
from .bounds import ARRAY_MAX, EXTENDS_DEPTH_MAX, FILE_SIZE_MAX, INTEGER_MAX, KEY_MAX, NESTING_MAX, STRING_MAX
from .errors import ScenarioError, check_input_path, show_key, show_value


def read_merged(path: Path, seen: tuple[Path, ...]) -> dict:
    if len(seen) > EXTENDS_DEPTH_MAX:
        raise ScenarioError(f"{path}: the scenario.extends chain is longer than {EXTENDS_DEPTH_MAX} files")
    return _extend(path, _read_toml(path), seen)


def _extend(path: Path, data: dict, seen: tuple[Path, ...] = ()) -> dict:
    """The tables ``data`` of the file ``path`` over those of the file it ``extends`` (if any):
    key by key, a ``[study]`` table too (a study extends a study), save that a ``[study.vary]``
    key's distribution replaces the parent's whole; the parent's name, description and sweep are
    its own."""
    head = data.get("scenario", {})
    parent = head.get("extends") if isinstance(head, dict) else None
    if parent is None:
        return data
    parent_path = extends_path(path, parent)
    if parent_path in seen or parent_path == path.resolve():
        raise ScenarioError(f"{path}: scenario.extends = {show_value(parent)} makes a cycle")
    base = read_merged(parent_path, (*seen, path.resolve()))
    base.get("scenario", {}).pop("name", None)
    base.get("scenario", {}).pop("description", None)
    base.pop("sweep", None)
    merged = _merge(base, data)
    merged["scenario"].pop("extends", None)
    vary = data.get("study", {}).get("vary") if isinstance(data.get("study"), dict) else None
    if isinstance(vary, dict) and isinstance(merged["study"].get("vary"), dict):
        merged["study"]["vary"].update(deep_copy(vary))  # a distribution is one value, not a table to merge
    return merged


def extends_path(path: Path, parent: Any) -> Path:
    """The file that ``extends = parent`` in the file ``path`` names: a path relative to ``path``'s
    folder, else a shipped scenario or study by name as the commands take it (``puma560-sine``,
    ``sweeps/onedof-alpha``, ``puma560-paper-choices``); the one resolver of ``extends`` for every
    TOML file built on scenarios (scenarios, studies, tuning sets, a protocol's files)."""
    if not isinstance(parent, str):
        raise ScenarioError(f"{path}: scenario.extends must be a file name (string)")
    try:
        parent_path = (path.parent / parent).resolve()
        if not parent_path.is_file():  # not beside the file: a shipped scenario by name, as `run` takes it
            parent_path = _shipped(parent) or parent_path
        found = parent_path.is_file()
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL byte
        raise ScenarioError(f"{path}: scenario.extends = {show_value(parent)} is not a usable path ({exc})") from None
    if not found:
        raise ScenarioError(
            f"{path}: scenario.extends = {show_value(parent)}: no such file beside it, nor a shipped scenario "
            "or study of that name (`fuzzy-foaic list`)"
        )
    return parent_path


def extends_chain(path: Path) -> list[Path]:
    """``path`` and every file its ``extends`` chain reads, resolved as :func:`extends_path` does
    (each once, the file first); the chain's errors are the loader's one-line ones."""
    out: list[Path] = []
    p: Path | None = Path(path).resolve()
    while p is not None:
        if p in out:
            raise ScenarioError(f"{out[-1]}: scenario.extends makes a cycle")
        if len(out) > EXTENDS_DEPTH_MAX:
            raise ScenarioError(f"{path}: the scenario.extends chain is longer than {EXTENDS_DEPTH_MAX} files")
        out.append(p)
        head = _read_toml(p).get("scenario", {})
        parent = head.get("extends") if isinstance(head, dict) else None
        p = extends_path(p, parent) if parent is not None else None
    return out


def _shipped(name: str) -> Path | None:
    """The shipped scenario or study ``name`` names (``puma560-sine``, ``puma560-sine.toml``,
    ``sweeps/onedof-alpha``, ``studies/puma560-paper-choices``, ``puma560-paper-choices``), or ``None``."""
    stem = name.replace("\\", "/").removeprefix("./").removeprefix("scenarios/").removesuffix(".toml")
    folder = scenarios_dir()
    for candidate in (folder / f"{stem}.toml", folder / "sweeps" / f"{stem}.toml", folder / "studies" / f"{stem}.toml"):
        if ".." not in stem.split("/") and candidate.is_file():
            return candidate.resolve()
    return None


def _read_toml(path: Path) -> dict:
    """One file, parsed, within :data:`FILE_SIZE_MAX` and :data:`NESTING_MAX`; errors name the file."""
    try:
        if not check_input_path(path).is_file():
            raise ScenarioError(f"{path}: scenario file not found")
        size = path.stat().st_size
        if size > FILE_SIZE_MAX:
            raise ScenarioError(f"{path}: {size} bytes; allowed: a scenario file of at most {FILE_SIZE_MAX} bytes")
        with path.open("rb") as fh:
            blob = fh.read(FILE_SIZE_MAX + 1)
    except ScenarioError:
        raise
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise ScenarioError(f"{path}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if len(blob) > FILE_SIZE_MAX:
        raise ScenarioError(f"{path}: allowed: a scenario file of at most {FILE_SIZE_MAX} bytes")
    if blob.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ScenarioError(f"{path}: UTF-16 text (its byte-order mark); scenario files are UTF-8 TOML: save it as UTF-8")
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); scenario files are UTF-8 TOML") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write: not part of the TOML
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(f"{path}: nested deeper than {NESTING_MAX} levels") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # ValueError: an integer of over 4300 digits
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    if not data:
        raise ScenarioError(f"{path}: an empty scenario file (no keys); expected at least a [scenario] table")
    try:
        check_document(data, "", 0)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return data


def check_document(node: Any, where: str, depth: int) -> None:
    """Bounds on a TOML value, iteratively: nesting, key and string lengths, array sizes, 64-bit
    integers; no dates or times (a scenario has none)."""
    stack = [(node, where, depth)]
    while stack:
        value, path, level = stack.pop()
        if isinstance(value, dict | list) and level >= NESTING_MAX + 1:
            raise ScenarioError(f"{path or 'scenario'}: nested deeper than {NESTING_MAX} levels; allowed: {NESTING_MAX}")
        if isinstance(value, dict):
            for key, item in value.items():
                if not isinstance(key, str) or len(key) > KEY_MAX or not key.isprintable():
                    raise ScenarioError(
                        f"{path + '.' if path else ''}{show_key(key)}: a key is at most {KEY_MAX} printable characters"
                    )
                stack.append((item, f"{path}.{key}" if path else key, level + 1))
        elif isinstance(value, list):
            if len(value) > ARRAY_MAX:
                raise ScenarioError(f"{path}: {len(value)} items; allowed: at most {ARRAY_MAX}")
            stack.extend((item, f"{path}[{i}]", level + 1) for i, item in enumerate(value))
        elif isinstance(value, str):
            if len(value) > STRING_MAX:
                raise ScenarioError(f"{path}: a string of {len(value)} characters; allowed: at most {STRING_MAX}")
        elif isinstance(value, bool | float):
            pass
        elif isinstance(value, int):
            if abs(value) > INTEGER_MAX:
                raise ScenarioError(f"{path} = {show_value(value)}: allowed: integers of 64 bits (|n| <= 2^63 - 1)")
        else:
            raise ScenarioError(f"{path} = {show_value(value)}: a {type(value).__name__} is not a scenario value")


def _merge(base: dict, top: dict) -> dict:
    """A copy of ``base`` with the tables of ``top`` merged in, key by key (``extends``)."""
    out = deep_copy(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = deep_copy(value)
    return out


def deep_copy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: deep_copy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [deep_copy(v) for v in d]
    return d


read_toml = _read_toml
"""Public names of the file and table helpers, for readers of other TOML files built on scenarios
(studies): the same bounds (file size, nesting, ``extends`` depth and cycles) and one-line errors."""
extend_tables = _extend
copy_tables = deep_copy
