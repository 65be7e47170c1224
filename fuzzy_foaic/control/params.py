"""Declared parameters: frozen dataclasses whose fields carry their unit, range and search range.

A strategy's ``Params`` is a frozen dataclass built from :func:`param` fields::

    @dataclass(frozen=True)
    class Params(Validated):
        kp: float = param(2e-5, unit="m/(N s)", low=0.0, doc="proportional gain", search=(1e-6, 1e-4, "log"))

:func:`build_params` (what the bench, ``--set``, the tuner and the Gymnasium
environment build parameters with) checks every field against its declared range,
choices and type whatever the base class (:func:`validate`; :class:`Validated` does
the same in ``__post_init__``, for instances made in code) and raises a one-line ``ValueError`` naming the field and the
allowed range, the same message the scenario keys give. The declared search
ranges are what the equal-budget tuner explores (:func:`search_space`).
Nested groups (a field whose type is another :class:`Validated` dataclass)
are allowed; their parameters are named with dots (``impedance.mass``).

:func:`columns` makes the parameters of many worlds one object of the same class, each field an
array of one value per world (what a built-in's batched form is constructed from).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._check import check_choice, check_int, check_range, did_you_mean
from . import lanes

_META = "fuzzy_foaic"


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` of a parameter class, once per class (it is slow and called per instance)."""
    return typing.get_type_hints(cls)


@dataclass(frozen=True)
class ParamInfo:
    """What a :func:`param` field declares."""

    unit: str
    doc: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True
    choices: tuple[str, ...] | None = None
    search: tuple[float, float, str] | None = None
    """``(low, high, "linear" | "log")``: the range a tuner explores (inside the allowed range)."""


def param(
    default: Any,
    *,
    unit: str = "",
    doc: str = "",
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = True,
    high_open: bool = True,
    choices: tuple[str, ...] | None = None,
    search: tuple[float, float, str] | tuple[float, float] | None = None,
) -> Any:
    """A dataclass field with its unit, documentation, allowed range and optional search range.

    ``low``/``high`` bound the allowed values (open ends by default; an infinite
    end is always open); ``choices`` makes a string field an enumeration;
    ``search = (lo, hi[, "log"])`` declares it tunable over that range.
    """
    if search is not None:
        lo, hi, *scale = search
        scale_name = scale[0] if scale else "linear"
        if scale_name not in ("linear", "log"):
            raise ValueError(f"search scale {scale_name!r}: choose 'linear' or 'log'")
        if not lo < hi or (scale_name == "log" and lo <= 0.0):
            raise ValueError(f"search range ({lo!r}, {hi!r}) is empty or not positive on a log scale")
        search = (float(lo), float(hi), scale_name)
    info = ParamInfo(unit, doc, low, high, low_open, high_open, choices, search)
    return dataclasses.field(default=default, metadata={_META: info})


def info(cls_or_obj: Any, name: str) -> ParamInfo | None:
    """The :class:`ParamInfo` of field ``name``, ``None`` for a plain field."""
    for f in dataclasses.fields(cls_or_obj):
        if f.name == name:
            return f.metadata.get(_META)
    raise KeyError(name)


def validate(obj: Any) -> None:
    """Check every :func:`param` field of the parameter dataclass ``obj`` against its declared
    range, choices and type: a one-line ``ValueError`` naming the field and the allowed range.
    A field holding an array (:func:`columns`) is checked value by value."""
    hints = _hints(type(obj))
    for f in dataclasses.fields(obj):
        meta: ParamInfo | None = f.metadata.get(_META)
        if meta is None:
            continue
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            _check_lanes(f.name, value, meta, hints.get(f.name))
        else:
            _check_value(f.name, value, meta, hints.get(f.name))


def _check_value(name: str, value: Any, meta: ParamInfo, kind: Any) -> None:
    """One value of field ``name`` against its declaration (:func:`validate`)."""
    if meta.choices is not None:
        check_choice(name, value, meta.choices)
    elif kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} = {value!r} must be true or false")
    elif kind is int:
        hi = None if math.isinf(meta.high) else int(meta.high)
        check_int(name, value, int(meta.low) if math.isfinite(meta.low) else -(2**63), hi)
    elif kind is float:
        check_range(name, value, meta.low, meta.high, lo_open=meta.low_open, hi_open=meta.high_open)


def _check_lanes(name: str, value: np.ndarray, meta: ParamInfo, kind: Any) -> None:
    """Every value of an array field (:func:`columns`): the checks of :func:`_check_value`, at once."""
    if meta.choices is not None:
        lanes.check_choice(name, value, meta.choices)
    elif kind is int:
        hi = None if math.isinf(meta.high) else int(meta.high)
        lanes.check_int(name, value, int(meta.low) if math.isfinite(meta.low) else -(2**63), hi)
    elif kind is float:
        lanes.check_range(name, value, meta.low, meta.high, lo_open=meta.low_open, hi_open=meta.high_open)
    else:
        for v in value.tolist():
            _check_value(name, v, meta, kind)


_DTYPES = {float: np.float64, int: np.int64, bool: np.bool_, str: np.str_}
"""The array type of a field of each declared type in :func:`columns` (any other: ``object``)."""


def columns(items: Sequence[Any]) -> Any:
    """The parameters of ``len(items)`` worlds as one object: the items' own dataclass, every
    field a 1-D array of the items' values, one lane per world (nested groups likewise).

    Every field is taken from the dataclass itself, none from a list kept by hand, so no world's
    value can be left out; the object is built, and validated value by value, as any other. A
    part constructed from it is the batched form of the part that one item makes
    (:mod:`~fuzzy_foaic.control.lanes`); what must be one value for a batch (a law's form, a
    memory length) the part reads with :func:`~fuzzy_foaic.control.lanes.one`."""
    if not items:
        raise ValueError("columns: expected the parameters of at least one world")
    cls = type(items[0])
    if not dataclasses.is_dataclass(cls) or any(type(it) is not cls for it in items):
        raise ValueError(f"columns: expected instances of one dataclass, got {sorted({type(it).__name__ for it in items})}")
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        values = [getattr(it, f.name) for it in items]
        kind = hints.get(f.name)
        if is_group(kind) or dataclasses.is_dataclass(values[0]):
            kwargs[f.name] = columns(values)
        else:
            kwargs[f.name] = _lanes(values, _DTYPES.get(kind, object))
    return cls(**kwargs)


def _lanes(values: list[Any], dtype: Any) -> np.ndarray:
    if dtype is not object:
        return np.array(values, dtype=dtype)
    out = np.empty(len(values), dtype=object)  # one entry per world, whatever each value is
    for i, v in enumerate(values):
        out[i] = v
    return out


class Validated:
    """Mixin for frozen parameter dataclasses: checks every :func:`param` field's declared range
    when an instance is made (:func:`validate`). Optional for a strategy's ``Params``:
    :func:`build_params` validates a plain dataclass the same way."""

    def __post_init__(self) -> None:
        validate(self)


def is_group(kind: Any) -> bool:
    """A nested parameter group: a dataclass type."""
    return isinstance(kind, type) and dataclasses.is_dataclass(kind)


def build_params(cls: type, table: Mapping[str, Any], path: str) -> Any:
    """Validate a TOML table into ``cls`` (nested groups from sub-tables).

    Errors are one-line ``ValueError`` s prefixed with ``path`` (the dotted key of
    the table): unknown keys, wrong types, out-of-range values. Every declared range is
    enforced whether or not ``cls`` derives from :class:`Validated` (:func:`validate`).
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"{path}: expected a table, got {type(table).__name__}")
    hints = _hints(cls)
    fields = [f.name for f in dataclasses.fields(cls) if f.init]
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in fields:
            raise ValueError(f"{path}.{key}: unknown key; allowed: {', '.join(fields)}{did_you_mean(key, fields)}")
        kind = hints[key]
        if is_group(kind):
            kwargs[key] = value if isinstance(value, kind) else build_params(kind, value, f"{path}.{key}")
            continue
        kwargs[key] = _coerce(f"{path}.{key}", value, kind)
    try:
        obj = cls(**kwargs)
        if not isinstance(obj, Validated):
            validate(obj)
    except ValueError as exc:
        raise ValueError(f"{path}.{exc}") from None
    return obj


def _coerce(path: str, value: Any, kind: Any) -> Any:
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path} = {value!r}: expected a number")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{path} = {value!r}: expected an integer")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{path} = {value!r}: expected true or false")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"{path} = {value!r}: expected a string")
        return value
    return value


def flatten(params: Any, prefix: str = "") -> dict[str, Any]:
    """Every field of a (nested) parameter dataclass as ``{"group.key": value}``."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(flatten(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def search_space(cls: type, groups: tuple[str, ...] | None = None, prefix: str = "") -> dict[str, tuple[float, float, str, type]]:
    """The tunable parameters of ``cls``: ``{"group.key": (low, high, scale, type)}``.

    ``groups`` restricts nested groups to those named (a strategy declares which
    of a shared parameter family it uses).
    """
    hints = _hints(cls)
    out: dict[str, tuple[float, float, str, type]] = {}
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        if is_group(kind):
            if groups is None or f.name in groups:
                out.update(search_space(kind, None, f"{prefix}{f.name}."))
            continue
        meta: ParamInfo | None = f.metadata.get(_META)
        if meta is not None and meta.search is not None:
            lo, hi, scale = meta.search
            out[f"{prefix}{f.name}"] = (lo, hi, scale, kind)
    return out


def describe(cls: type, prefix: str = "") -> list[tuple[str, str, str, str, Any]]:
    """Rows ``(name, type, unit, allowed, default)`` of every declared parameter (for docs and ``list``)."""
    hints = _hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        if is_group(kind):
            rows += describe(kind, f"{prefix}{f.name}.")
            continue
        meta: ParamInfo | None = f.metadata.get(_META)
        default = f.default if f.default is not dataclasses.MISSING else None
        if meta is None:
            rows.append((prefix + f.name, getattr(kind, "__name__", str(kind)), "", "", default))
            continue
        if meta.choices is not None:
            allowed = " | ".join(meta.choices)
        else:
            left = "(" if meta.low_open or math.isinf(meta.low) else "["
            right = ")" if meta.high_open or math.isinf(meta.high) else "]"
            allowed = f"{left}{meta.low:g}, {meta.high:g}{right}"
        rows.append((prefix + f.name, getattr(kind, "__name__", str(kind)), meta.unit, allowed, default))
    return rows
