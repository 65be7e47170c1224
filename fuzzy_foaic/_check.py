"""Input validation helpers: one-line ``ValueError`` naming the field and the allowed range."""

from __future__ import annotations

import math
from collections.abc import Iterable


def check_range(
    name: str,
    value: float,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = True,
    hi_open: bool = True,
) -> None:
    """Raise ``ValueError`` unless ``value`` is a finite number in the interval.

    The interval is ``(lo, hi)`` with each end open or closed as requested; an
    infinite end is always open. The message names the field and the range.
    """
    left = "(" if lo_open or math.isinf(lo) else "["
    right = ")" if hi_open or math.isinf(hi) else "]"
    allowed = f"{left}{_fmt(lo)}, {_fmt(hi)}{right}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} = {value!r} must be a number in {allowed}")
    try:
        ok = math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        ok = False
    ok = ok and (value > lo if lo_open else value >= lo)
    ok = ok and (value < hi if hi_open else value <= hi)
    if not ok:
        raise ValueError(f"{name} = {value!r} is out of range: allowed {allowed}")


def check_int(name: str, value: int, lo: int, hi: int | None = None) -> None:
    """Raise ``ValueError`` unless ``value`` is an integer in ``[lo, hi]``."""
    allowed = f"[{lo}, {hi if hi is not None else 'inf'}]"
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} = {value!r} must be an integer in {allowed}")
    if value < lo or (hi is not None and value > hi):
        raise ValueError(f"{name} = {value!r} is out of range: allowed integers in {allowed}")


def check_choice(name: str, value: str, choices: Iterable[str]) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} = {value!r} is not allowed: choose one of {listed}")


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def did_you_mean(word: object, known: Iterable[str]) -> str:
    """``"; did you mean X?"`` for the closest of ``known`` to a misspelled ``word``, else ``""``."""
    import difflib

    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""
