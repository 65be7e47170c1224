"""The tuning objective: a small arithmetic expression over run metrics, and the failure penalty.

An objective is an expression such as ``rms_error_pct + 0.5 * overshoot_pct`` made only of
metric names (:data:`METRICS`), numbers, ``+ - * /`` and parentheses; it is parsed with
:mod:`ast` and evaluated without ``eval``. Lower is better.

Over a set of runs (a trial's training scenarios) each metric the expression names is
averaged first, then the expression is evaluated on the averages. A set in which any run
*failed* (unstable, never in contact, or contact lost in the tracking stage: the study's
``failed``; a plug-in strategy that raised or gave a non-number is an unstable run, stop
reason ``strategy_error``, so its trial scores the penalty and the tuning goes on) gets
:data:`PENALTY` instead, and so does a set where a named metric is missing
(e.g. ``settling_time_s`` of a run that never settles) or the expression is not finite
(a division by zero).
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..scenario import ScenarioError
from ..study.columns import RESULT_METRICS

METRICS = RESULT_METRICS
"""The names an objective may use (the study's per-run metrics, wall-clock ones left out)."""

DEFAULT_OBJECTIVE = "rms_error_pct + 0.5 * overshoot_pct"

PENALTY = 1.0e6
"""Objective of a failed trial. Far above what a run that stays in contact with a bounded force
reaches with the default expression: the force stays below ``plant.force_limit_n`` (1000 N in the
shipped scenarios), so with ``f_d`` = 10 N each percentage metric stays below 10^4 %."""

OBJECTIVE_MAX_CHARS = 1000
"""The longest ``--objective`` expression [characters]."""

OBJECTIVE_MAX_DEPTH = 100
"""The deepest ``--objective`` expression: operators and parentheses nested (``a + b + c`` is 2 deep)."""

_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
        ast.Div: lambda a, b: a / b}


@dataclass(frozen=True)
class Objective:
    """A parsed objective expression."""

    text: str
    tree: ast.Expression
    names: tuple[str, ...]
    """The metric names it uses, in order of first appearance."""

    def evaluate(self, values: Mapping[str, float]) -> float:
        """The expression on ``values`` (metric name -> number); ``nan`` on a division by zero."""
        try:
            return float(_eval(self.tree.body, values))
        except ZeroDivisionError:
            return math.nan

    def of_runs(self, records: Sequence[Mapping]) -> tuple[float, dict[str, float | None]]:
        """``(objective, averaged metrics)`` of a set of run records (as from
        :func:`fuzzy_foaic.study.execute.run_row`): :data:`PENALTY` when a run failed, a used
        metric is missing, or the value is not finite."""
        means: dict[str, float | None] = {}
        for m in METRICS:
            vals = [r.get(m) for r in records]
            means[m] = None if not vals or any(v is None for v in vals) else sum(vals) / len(vals)
        if not records or any(r.get("failed") for r in records) or any(means[n] is None for n in self.names):
            return PENALTY, means
        value = self.evaluate({n: means[n] for n in self.names})
        return (value if math.isfinite(value) else PENALTY), means


def parse_objective(text: str) -> Objective:
    """Parse ``text``; a :class:`ScenarioError` (one line naming ``--objective``) when it is not
    an expression of metric names, numbers, ``+ - * /`` and parentheses."""
    allowed = f"metric names ({', '.join(METRICS)}), numbers, + - * / and parentheses"
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError(f"--objective {text!r}: expected an expression of {allowed}")
    shown = repr(text) if len(text) <= 60 else repr(text[:57]) + "..."
    if len(text) > OBJECTIVE_MAX_CHARS:
        raise ScenarioError(f"--objective {shown}: {len(text)} characters; allowed: at most {OBJECTIVE_MAX_CHARS}")
    level = parens = 0
    for c in text:  # parentheses first: the parser has a limit of its own (200)
        level += (c == "(") - (c == ")")
        parens = max(parens, level)
    if parens > OBJECTIVE_MAX_DEPTH:
        raise ScenarioError(f"--objective {shown}: nested {parens} deep; allowed: at most {OBJECTIVE_MAX_DEPTH}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, RecursionError, MemoryError):  # too many parentheses: the parser's own limit
        raise ScenarioError(f"--objective {shown}: not a valid expression; use {allowed}") from None
    depth = _depth(tree.body)
    if depth > OBJECTIVE_MAX_DEPTH:
        raise ScenarioError(f"--objective {shown}: nested {depth} deep; allowed: at most {OBJECTIVE_MAX_DEPTH}")
    names: list[str] = []
    for node in sorted(ast.walk(tree.body), key=lambda n: (getattr(n, "col_offset", 0), type(n).__name__)):
        if isinstance(node, ast.Name):
            if node.id not in METRICS:
                raise ScenarioError(f"--objective {text!r}: unknown name {node.id!r}; allowed: {allowed}")
            if node.id not in names:
                names.append(node.id)
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ScenarioError(f"--objective {text!r}: {node.value!r} is not a number; allowed: {allowed}")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _OPS:
                raise ScenarioError(f"--objective {text!r}: operator not allowed; allowed: {allowed}")
        elif isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, (ast.UAdd, ast.USub)):
                raise ScenarioError(f"--objective {text!r}: operator not allowed; allowed: {allowed}")
        elif not isinstance(node, (ast.Load, ast.operator, ast.unaryop)):
            raise ScenarioError(f"--objective {text!r}: {type(node).__name__} not allowed; allowed: {allowed}")
    if not names:
        raise ScenarioError(f"--objective {text!r}: names no metric; allowed: {allowed}")
    for node in ast.walk(tree.body):  # a constant divisor of zero would score every trial as failed
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            if not any(isinstance(n, ast.Name) for n in ast.walk(node.right)):
                try:
                    divisor = _eval(node.right, {})
                except (ZeroDivisionError, OverflowError):
                    divisor = math.nan
                if divisor == 0.0 or not math.isfinite(divisor):
                    raise ScenarioError(f"--objective {text!r}: a constant divisor that is zero or not finite; "
                                        "allowed: a finite non-zero divisor")
    return Objective(text.strip(), tree, tuple(names))


def _depth(root: ast.AST) -> int:
    """How deep the operators of ``root`` nest (a name or number is 0), without recursion."""
    deepest, stack = 0, [(root, 0)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack += [(child, d + 1) for child in ast.iter_child_nodes(node) if not isinstance(child, (ast.operator, ast.unaryop, ast.expr_context))]
    return deepest


def _eval(node: ast.AST, values: Mapping[str, float]) -> float:
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return float(values[node.id])
    if isinstance(node, ast.UnaryOp):
        v = _eval(node.operand, values)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        return _OPS[type(node.op)](_eval(node.left, values), _eval(node.right, values))
    raise TypeError(type(node).__name__)  # parse_objective admits nothing else
