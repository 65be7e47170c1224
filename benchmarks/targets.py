"""Targets of the speed scripts: each figure printed beside its target, and ``--check``.

Every ``benchmarks/bench_*.py`` measures figures (ratios against a reference timed
in the same run) and compares each with its target. It prints a table (figure,
measured value, target, met or NOT met) and, as its LAST line, one machine-readable
line ``RESULT {json}`` that ``benchmarks/run_all.py`` (``make speed``) collects::

    RESULT {"script": "bench_loop", "figures": [{"key": "ratio", "figure": "...",
            "value": 4.8, "op": "<=", "target": 2.0, "unit": "x", "met": false}, ...]}

With ``--check`` a script exits with status 1 when a target is missed (0 when all
are met). ``--target KEY=LIMIT`` replaces the limit of every figure with that key
(e.g. ``--target ratio=3``), for a machine of another class, or to test the verdict.
Use from a script::

    parser = argparse.ArgumentParser(...)
    targets.add_arguments(parser, {"ratio": ("<=", 2.0)})
    args = parser.parse_args()
    checks = targets.Checks("bench_loop", args)
    checks.add("ratio", "full / bare control step", measured, "x")
    raise SystemExit(checks.finish())
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass

OPS = ("<=", ">=")


@dataclass(frozen=True)
class Figure:
    """One measured figure and its target: met when ``value <op> target``."""

    key: str
    figure: str
    value: float
    op: str
    target: float
    unit: str = ""

    @property
    def met(self) -> bool:
        if not math.isfinite(self.value):
            return False
        return self.value <= self.target if self.op == "<=" else self.value >= self.target


def _limit(text: str) -> tuple[str, float]:
    key, sep, value = text.partition("=")
    try:
        if not sep or not key:
            raise ValueError
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected KEY=NUMBER, got {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser, defaults: dict[str, tuple[str, float]]) -> None:
    """``--check`` and ``--target KEY=LIMIT`` (``defaults``: key -> (op, limit))."""
    keys = ", ".join(f"{k} {op} {v:g}" for k, (op, v) in defaults.items())
    parser.set_defaults(_target_defaults=dict(defaults))
    parser.add_argument("--check", action="store_true", help="exit with status 1 when a target is missed")
    parser.add_argument(
        "--target", type=_limit, action="append", default=[], metavar="KEY=LIMIT",
        help=f"replace a target's limit (targets: {keys})",
    )  # fmt: skip


class Checks:
    """Collects a script's figures, prints them beside their targets, gives the exit status."""

    def __init__(self, script: str, args: argparse.Namespace) -> None:
        self.script = script
        self.check = bool(args.check)
        self.limits: dict[str, tuple[str, float]] = dict(args._target_defaults)
        for key, value in args.target:
            if key not in self.limits:
                raise SystemExit(f"error: --target {key}: no such target (choose from {', '.join(self.limits)})")
            self.limits[key] = (self.limits[key][0], value)
        self.figures: list[Figure] = []

    def add(self, key: str, figure: str, value: float, unit: str = "") -> Figure:
        op, limit = self.limits[key]
        f = Figure(key, figure, float(value), op, limit, unit)
        self.figures.append(f)
        return f

    def table(self) -> str:
        rows = [(f.figure, f"{f.value:.4g} {f.unit}".rstrip(), f"{f.op} {f.target:g} {f.unit}".rstrip(), "met" if f.met else "NOT met") for f in self.figures]
        return format_table(("figure", "measured", "target", "verdict"), rows)

    def finish(self) -> int:
        """Print the table and the ``RESULT`` line; the exit status (1: a target missed, with --check)."""
        print(self.table())
        missed = [f for f in self.figures if not f.met]
        if missed:
            print(f"{len(missed)} of {len(self.figures)} targets missed: " + ", ".join(f.figure for f in missed))
        doc = {"script": self.script, "figures": [asdict(f) | {"met": f.met} for f in self.figures]}
        print("RESULT " + json.dumps(doc), flush=True)
        return 1 if self.check and missed else 0


def format_table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    """A plain-text table with aligned columns."""
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    line = "  ".join(f"{{:<{w}}}" for w in widths)
    out = [line.format(*header), line.format(*("-" * w for w in widths))]
    out += [line.format(*map(str, r)) for r in rows]
    return "\n".join(s.rstrip() for s in out)


def parse_result(stdout: str) -> dict | None:
    """The ``RESULT`` document of a script's output (its last such line), or None."""
    for line in reversed(stdout.splitlines()):
        if line.startswith("RESULT "):
            try:
                return json.loads(line[len("RESULT ") :])
            except json.JSONDecodeError:
                return None
    return None


if __name__ == "__main__":
    sys.exit("targets.py is a helper of the speed scripts; run benchmarks/run_all.py")
