"""One world or many: a law's numbers as floats or as lanes, and the few operations beyond ``+ - * /``.

A law's arithmetic is written once (``docs/batch.md``). A part is built from the control period
and its parameters, each numeric parameter a float (one world) or a 1-D NumPy array with one
*lane* per world (a batch); ``+ - * /`` then work element by element, on the coefficients the
constructor computes and on the state the step advances. What is not a number (a law's form, the
Grunwald-Letnikov memory, the Oustaloup order, the fuzzy inference) is one value for a batch
(:func:`one`). Every other operation goes through a helper: the construction-time ones here
(:func:`count`, :func:`each`, :func:`where`, the checks), the step-time ones as ``ops.<name>``
(:data:`FLOAT_OPS` for one world: plain Python, a conditional in a small function or a builtin;
:data:`LANE_OPS` for lanes: the NumPy operation). Each array form performs the same IEEE
operations as the float form, lane by lane, so a batch gives the single runs' numbers bit for
bit, except where noted (:func:`rowdot`).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from .._check import check_choice as _check_choice
from .._check import check_int as _check_int
from .._check import check_range as _check_range

# ----------------------------------------------------------------------------- construction


def count(*values: Any) -> int | None:
    """The number of lanes of ``values``: ``None`` when none is an array (one world), else the
    length shared by the arrays among them (floats among them hold for every lane)."""
    n = None
    for v in values:
        if isinstance(v, np.ndarray):
            if v.ndim != 1:
                raise ValueError(f"lanes: expected a float or a 1-D array of one value per world, got shape {v.shape}")
            if n is not None and v.shape[0] != n:
                raise ValueError(f"lanes: arrays of {n} and {v.shape[0]} worlds cannot share a batch")
            n = v.shape[0]
    return n


def joined(name: str, own: int | None, part: Any) -> int | None:
    """The lanes of a part made of ``part`` (another part, its ``lanes``): ``own`` and the part's
    must agree, the part's holding its own state (``ValueError`` naming ``name`` if not)."""
    theirs = part.lanes
    if own is not None and theirs != own:
        raise ValueError(f"{name}: built for {theirs} worlds, the law around it for {own}")
    return theirs


def spread(value: Any, lanes: int | None) -> Any:
    """``value`` for every lane: unchanged for one world or an array, else ``lanes`` copies."""
    if lanes is None or isinstance(value, np.ndarray):
        return value
    return np.full(lanes, value)


def one(name: str, value: Any) -> Any:
    """The one value of a structure parameter (not a number: it shapes the law): ``value`` for
    one world, else the value every lane holds (``ValueError`` naming ``name`` if two differ)."""
    if not isinstance(value, np.ndarray):
        return value
    values = value.tolist()
    first = values[0]
    for v in values[1:]:
        if v != first:
            raise ValueError(
                f"{name}: {first!r} and {v!r} cannot share a batch (group the worlds by their structure)"
            )
    return first


def each(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` for one world; for lanes, ``fn`` on each lane's Python floats, its results
    gathered into arrays (a tuple or list of results into a tuple or list of arrays).

    For the construction's transcendental functions (``pow`` with a per-lane exponent, ``tan``,
    Oustaloup's design): NumPy's vectorised forms need not round as the C library does, so each
    lane takes the float path itself."""
    n = count(*args)
    if n is None:
        return fn(*args)
    columns = [a.tolist() if isinstance(a, np.ndarray) else [a] * n for a in args]
    return _gather([fn(*lane) for lane in zip(*columns)])


def _gather(results: list[Any]) -> Any:
    first = results[0]
    if isinstance(first, (tuple, list)):
        if len({len(r) for r in results}) != 1:
            raise ValueError("lanes: worlds whose parts have different sizes cannot share a batch")
        return type(first)(_gather(list(col)) for col in zip(*results))
    return np.array(results)


def where(cond: Any, a: Any, b: Any) -> Any:
    """``a if cond else b`` for one world, lane by lane for an array ``cond`` (at construction)."""
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b


def check_range(name: str, value: Any, lo: Any = -math.inf, hi: Any = math.inf, *, lo_open: bool = True,
                hi_open: bool = True) -> None:  # fmt: skip
    """:func:`fuzzy_foaic._check.check_range` for a float, for every lane of an array (the bounds
    floats or lanes too): the one-line error names the field and the range (the first lane out
    of it)."""
    n = count(value, lo, hi)
    if n is None:
        _check_range(name, value, lo, hi, lo_open=lo_open, hi_open=hi_open)
        return
    v, low, high = (spread(x, n) for x in (value, lo, hi))
    if all(x.dtype.kind in "fiu" for x in (v, low, high)):  # at once (a real lane is a number)
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(v) & ((v > low) if lo_open else (v >= low)) & ((v < high) if hi_open else (v <= high))
        if ok.all():
            return
    for lane in zip(v.tolist(), low.tolist(), high.tolist()):  # the first lane out of range raises
        _check_range(name, *lane, lo_open=lo_open, hi_open=hi_open)


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> None:
    """:func:`fuzzy_foaic._check.check_int` for an integer, for every lane of an array."""
    if not isinstance(value, np.ndarray):
        _check_int(name, value, lo, hi)
        return
    if value.dtype.kind in "iu" and (value >= lo).all() and (hi is None or (value <= hi).all()):
        return
    for v in value.tolist():
        _check_int(name, v, lo, hi)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    """:func:`fuzzy_foaic._check.check_choice` for a string, for every lane of an array."""
    if not isinstance(value, np.ndarray):
        _check_choice(name, value, choices)
        return
    if value.dtype.kind == "U" and np.isin(value, choices).all():
        return
    for v in value.tolist():
        _check_choice(name, v, choices)


def zeros(lanes: int | None) -> Any:
    """``0.0`` for one world (``lanes is None``), else an array of ``lanes`` zeros."""
    return 0.0 if lanes is None else np.zeros(lanes)


def slots(count_: int, lanes: int | None) -> Any:
    """``count_`` zeros to fill by subscripts (:meth:`_LaneOps.cells`): a list for one world, a
    ``(count_, lanes)`` array."""
    return [0.0] * count_ if lanes is None else np.zeros((count_, lanes))


# ----------------------------------------------------------------------------- stepping


def anywhere(cond: Any) -> bool:
    """``cond`` for a bool, whether any lane holds it for an array (a law skips work no lane needs)."""
    if isinstance(cond, np.ndarray):
        return bool(cond.any())
    return bool(cond)


def rowdot(a: np.ndarray, b: np.ndarray) -> Any:
    """``a . b`` along the last axis: a float for 1-D arrays, one value per lane (row) for 2-D.

    The one operation whose lanes are not bit for bit the single run's: BLAS sums a 1-D dot
    product in its own order, the row-wise form (NumPy's pairwise sum of each row, whatever the
    number of rows) in another (a few ulp apart)."""
    if a.ndim == 1:
        return float(a @ b)
    return (a * b).sum(axis=-1)


def _select(cond, a, b):
    """``a if cond else b``."""
    return a if cond else b


def _less(a, b):
    """``a if a < b else b``: the smaller (``b`` on a tie); a NaN ``b`` gives ``b``."""
    return a if a < b else b


def _more(a, b):
    """``b if b > a else a``: the larger (``a`` on a tie); a NaN ``a`` gives ``a``."""
    return b if b > a else a


def _clip(x, lo, hi):
    """``x`` clipped to ``[lo, hi]`` (a NaN stays NaN)."""
    return lo if x < lo else hi if x > hi else x


class _FloatOps:
    """The step's helpers for one world: plain Python (a conditional in a function, or a builtin:
    a call costs about as much as the operation; ``min``/``max`` cost three times more)."""

    select = staticmethod(_select)
    less = staticmethod(_less)
    more = staticmethod(_more)
    clip = staticmethod(_clip)
    anywhere = bool
    floor = math.floor
    take = operator.getitem
    """``table[index]``: a row of a table of constants."""
    cells = operator.getitem
    """``table[index]``: a row of subscripts into :func:`slots` (one world: plain integers)."""


class _LaneOps:
    """The same helpers for lanes: the NumPy operations, lane by lane (where they differ from the
    float form, only between ``0.0`` and ``-0.0`` on a tie, which the laws never compare)."""

    select = staticmethod(np.where)
    less = staticmethod(np.minimum)
    more = staticmethod(np.maximum)

    @staticmethod
    def clip(x, lo, hi):
        return np.minimum(np.maximum(x, lo), hi)

    @staticmethod
    def anywhere(cond):
        return bool(cond.any())

    floor = staticmethod(np.floor)

    @staticmethod
    def take(table, index):
        """Each lane's row of ``table``, the row's entries along the first axis (so that
        ``a, b = ops.take(table, index)`` unpacks as it does for one world)."""
        return np.asarray(table)[index.astype(np.intp)].T

    @staticmethod
    def cells(table, index):
        """Each lane's row of ``table`` as subscripts of a ``(count, lanes)`` :func:`slots`
        array: entry ``k`` of the row is ``(k_per_lane, lane)``, so that ``w[k]`` reads and
        ``w[k] = v`` writes each lane's own slot."""
        rows = np.asarray(table)[index.astype(np.intp)].T
        lane = np.arange(rows.shape[1])
        return tuple((r, lane) for r in rows)


FLOAT_OPS = _FloatOps()
LANE_OPS = _LaneOps()
