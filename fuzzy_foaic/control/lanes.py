"""One world or many: the few operations a law needs beyond ``+ - * /``, for a float or for lanes.

A law's arithmetic is written once (``docs/batch.md``). Its coefficients and state are
plain floats for one world, or 1-D NumPy arrays with one *lane* per world for a batch
(:meth:`~fuzzy_foaic.control.strategies.AdmittanceStrategy.stack`); ``+ - * /`` need
nothing more, and every other operation goes through a helper of ``ops`` (:data:`FLOAT_OPS`
for one world: a plain Python expression, which :func:`kernel` inlines; :data:`LANE_OPS` for
lanes: the array operation). Each array form performs the same IEEE operations as the
float form, lane by lane, so a batch gives the single runs' numbers bit for bit, except
where noted (:func:`rowdot`).
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def anywhere(cond: Any) -> bool:
    """``cond`` for a bool, whether any lane holds it for an array (a law skips work no lane needs)."""
    if isinstance(cond, np.ndarray):
        return bool(cond.any())
    return bool(cond)


def slots(count: int, lanes: int | None) -> Any:
    """``count`` zeros to fill by ``ops.put``: a list for one world, a (count, lanes) array."""
    return [0.0] * count if lanes is None else np.zeros((count, lanes))


def rowdot(a: np.ndarray, b: np.ndarray) -> Any:
    """``a . b`` along the last axis: a float for 1-D arrays, one value per lane (row) for 2-D.

    The one operation whose lanes are not bit for bit the single run's: BLAS sums a 1-D dot
    product in its own order, the row-wise form (NumPy's pairwise sum of each row, whatever the
    number of rows) in another (a few ulp apart)."""
    if a.ndim == 1:
        return float(a @ b)
    return (a * b).sum(axis=-1)


def zeros(lanes: int | None) -> Any:
    """``0.0`` for one world (``lanes is None``), else an array of ``lanes`` zeros."""
    return 0.0 if lanes is None else np.zeros(lanes)


def stack(values: Sequence[float]) -> np.ndarray:
    """The lanes of a batch from one float per world."""
    return np.array([float(v) for v in values], dtype=float)


def same(parts: Sequence[Any], *attrs: str) -> None:
    """Raise ``ValueError`` unless every part has equal ``attrs`` (what a batch cannot vary)."""
    first = parts[0]
    for name in attrs:
        ref = getattr(first, name)
        for p in parts[1:]:
            if getattr(p, name) != ref:
                raise ValueError(
                    f"{type(first).__name__}.{name}: {ref!r} and {getattr(p, name)!r} cannot share a batch "
                    "(group the worlds by their structure)"
                )


class _FloatOps:
    """The helpers for one world: plain Python expressions (:func:`kernel` inlines most of them)."""

    @staticmethod
    def select(cond, a, b):
        """``a if cond else b``."""
        return a if cond else b

    @staticmethod
    def less(a, b):
        """``a if a < b else b`` (not ``min``: the same operand wins a tie)."""
        return a if a < b else b

    anywhere = staticmethod(bool)
    negate = staticmethod(lambda cond: not cond)
    floor = staticmethod(math.floor)

    @staticmethod
    def take(table, index):
        """``table[index]``."""
        return table[index]

    @staticmethod
    def at(slots_, index):
        """``slots_[index]``."""
        return slots_[index]

    @staticmethod
    def put(slots_, index, value):
        """``slots_[index] = value``."""
        slots_[index] = value


class _LaneOps:
    """The same helpers for lanes: the NumPy operations, lane by lane."""

    @staticmethod
    def select(cond, a, b):
        return np.where(cond, a, b)

    @staticmethod
    def less(a, b):
        return np.where(a < b, a, b)

    @staticmethod
    def anywhere(cond):
        return bool(cond.any())

    negate = staticmethod(np.logical_not)
    floor = staticmethod(np.floor)

    @staticmethod
    def take(table, index):
        """Each lane's row of ``table``, the row's entries along the first axis (so that
        ``a, b = ops.take(table, index)`` unpacks as it does for one world)."""
        return np.asarray(table)[index.astype(np.intp)].T

    @staticmethod
    def at(slots_, index):
        """``slots_[index]`` with one index per lane (each lane reads its own slot)."""
        return slots_[index.astype(np.intp), np.arange(index.shape[0])]

    @staticmethod
    def put(slots_, index, value):
        """``slots_[index] = value`` with one index per lane."""
        slots_[index.astype(np.intp), np.arange(index.shape[0])] = value


FLOAT_OPS = _FloatOps()
LANE_OPS = _LaneOps()


# ----------------------------------------------------------------------------- kernels

_KERNELS: set[str] = set()
"""Names of the functions made by :func:`kernel` (a kernel's float twin calls their twins)."""


class _Inline(ast.NodeTransformer):
    """``ops.select(c, a, b)`` -> ``(a if c else b)``, ``ops.less(a, b)`` -> ``(a if a < b else b)``,
    ``ops.anywhere(x)`` -> ``x``, ``ops.negate(x)`` -> ``(not x)``, ``ops.take(t, i)`` and
    ``ops.at(s, i)`` -> ``t[i]``, ``ops.put(s, i, v)`` -> ``s[i] = v``; a call of another kernel
    ``f(...)`` -> ``f.floats(...)``. Every other expression is left as written."""

    count = 0
    """Operands named so far (each inlined ``less`` names its two)."""

    @staticmethod
    def _helper(node: ast.AST) -> str | None:
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = node.func.value
            if isinstance(owner, ast.Name) and owner.id == "ops" and not node.keywords:
                return node.func.attr
        return None

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        name, args = self._helper(node), node.args
        if name == "select":
            return ast.IfExp(test=args[0], body=args[1], orelse=args[2])
        if name == "less":  # each operand evaluated once: (a if (a := x) < (b := y) else b)
            self.count += 1
            a, b = f"_less_a{self.count}", f"_less_b{self.count}"
            test = ast.Compare(
                ast.NamedExpr(ast.Name(a, ast.Store()), args[0]), [ast.Lt()], [ast.NamedExpr(ast.Name(b, ast.Store()), args[1])]
            )
            return ast.IfExp(test=test, body=ast.Name(a, ast.Load()), orelse=ast.Name(b, ast.Load()))
        if name == "anywhere":
            return args[0]
        if name == "negate":
            return ast.UnaryOp(ast.Not(), args[0])
        if name in ("take", "at"):
            return ast.Subscript(value=args[0], slice=args[1], ctx=ast.Load())
        if isinstance(node.func, ast.Name) and node.func.id in _KERNELS:
            node.func = ast.Attribute(value=node.func, attr="floats", ctx=ast.Load())
        return node

    def visit_Expr(self, node: ast.Expr) -> ast.AST:
        self.generic_visit(node)
        if self._helper(node.value) == "put":
            target, index, value = node.value.args
            return ast.Assign(targets=[ast.Subscript(value=target, slice=index, ctx=ast.Store())], value=value)
        return node


def kernel(fn: Callable) -> Callable:
    """Mark ``fn`` as a law's kernel: written once with the helpers as ``ops.<name>(...)``
    (``ops`` :data:`FLOAT_OPS` or :data:`LANE_OPS`), it runs as written on lanes, and
    ``fn.floats`` is its twin for one world: the same source compiled with the helpers
    inlined as Python conditionals and subscripts (:class:`_Inline`), so a single run pays no
    helper calls. The two forms perform the same arithmetic; a test checks them against each
    other."""
    _KERNELS.add(fn.__name__)
    source = textwrap.dedent(inspect.getsource(fn))
    tree = ast.parse(source)
    (definition,) = tree.body
    definition.decorator_list = []
    tree = ast.fix_missing_locations(_Inline().visit(tree))
    ast.increment_lineno(tree, fn.__code__.co_firstlineno - 1)
    namespace: dict[str, Any] = {}
    exec(compile(tree, inspect.getsourcefile(fn) or "<kernel>", "exec"), fn.__globals__, namespace)
    fn.floats = namespace[definition.name]
    return fn
