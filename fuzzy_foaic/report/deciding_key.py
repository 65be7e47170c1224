"""Which varied key decides a claim (the largest total Sobol index, told apart from the runner-up), or
how large a study would have to be to tell.

A key is named as deciding only when its total index's bootstrap 95 % interval (``ST +- ST_conf``,
:func:`fuzzy_foaic.study.sensitivity.sobol_indices`) lies wholly above the runner-up's and its
half-width is below :data:`HALF_WIDTH`. Otherwise the ordering is undecided, and the observed
variance says what base sample ``N`` of the Saltelli design would decide it: half-widths scale as
``1 / sqrt(N)``, so at ``N' = N r^2`` with

    ``r = max((hw_top + hw_second) / (ST_top - ST_second), hw_top / HALF_WIDTH)``

the intervals just part and the top half-width just reaches the limit. ``N'`` is rounded up to a
power of two (the sizes a Saltelli design takes) and is more than ``N`` (at ``N`` it is
undecided). Where the two indices are equal (the gap at most :data:`GAP`), no size decides it
from this variance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

HALF_WIDTH = 0.1
"""The largest bootstrap half-width of a deciding key's total index (exclusive)."""
GAP = 1e-6
"""Total indices this close are equal: no sample size tells them apart from this variance."""


def needed_base_samples(n: int, st_top: float, hw_top: float, st_second: float | None = None,
                        hw_second: float | None = None) -> int | None:  # fmt: skip
    """The base sample that would decide an undecided ordering (module docstring), ``None`` where
    nothing would (the gap at most :data:`GAP`, or a non-finite index or half-width). Without a
    runner-up (``st_second`` None) only the half-width counts. ``n`` itself where it is decided."""
    if n < 1:
        raise ValueError(f"n = {n}: allowed a base sample of at least 1")
    ratios = [hw_top / HALF_WIDTH]
    if st_second is not None:
        gap = st_top - st_second
        if not all(math.isfinite(v) for v in (gap, hw_top, hw_second if hw_second is not None else math.nan)):
            return None
        if gap <= GAP:
            return None
        ratios.append((hw_top + hw_second) / gap)
    elif not (math.isfinite(st_top) and math.isfinite(hw_top)):
        return None
    r = max(ratios)
    if r < 1.0:
        return n
    need = max(math.ceil(n * r * r * (1.0 - 1e-12)), n + 1)  # (1 - 1e-12): no power of two lost to rounding
    return 1 << (need - 1).bit_length()


@dataclass(frozen=True)
class KeyDecision:
    """The top key of a set of total indices and whether it decides."""

    key: str
    st: float
    half_width: float
    runner_up: str | None
    runner_st: float | None
    runner_half_width: float | None
    base_samples: int
    """The base sample the indices come from."""
    needed: int | None
    """The base sample that decides it (``base_samples`` where decided), ``None``: no size would."""

    @property
    def decided(self) -> bool:
        return self.needed == self.base_samples

    def cell(self) -> str:
        """The table's cell: the key with its ST, or "undecided" with the size that would decide it."""
        top = f"`{self.key}` (ST {self.st:.2f} +- {self.half_width:.2f})"
        if self.decided:
            return top
        second = (
            f", runner-up `{self.runner_up}` (ST {self.runner_st:.2f} +- {self.runner_half_width:.2f})"
            if self.runner_up is not None
            else ""
        )
        return f"undecided: {top}{second}; {self.remedy()}"

    def why(self) -> str:
        """Why an undecided ordering is undecided (empty where it is decided)."""
        if self.decided:
            return ""
        if self.runner_up is not None and self.needed is None:
            return f"the runner-up `{self.runner_up}` has the same index"
        reasons = []
        if self.runner_up is not None and self.st - self.half_width <= self.runner_st + self.runner_half_width:
            reasons.append(
                f"its interval overlaps the runner-up's (`{self.runner_up}`, ST {self.runner_st:.2f} +- "
                f"{self.runner_half_width:.2f})"
            )
        if not self.half_width < HALF_WIDTH:
            reasons.append(f"its half-width is {HALF_WIDTH:g} or more")
        return " and ".join(reasons)

    def remedy(self) -> str:
        """What an undecided ordering would need: ``would need base sample N`` or why none would."""
        if self.needed is None:
            return "not decidable from this variance (the top two indices are equal)"
        return f"would need base sample {self.needed} (this one: {self.base_samples})"


def decide(indices: dict | None, base_samples: int) -> KeyDecision | None:
    """The :class:`KeyDecision` of ``indices`` (key -> ``{"ST", "ST_conf", ...}``, as
    :func:`~fuzzy_foaic.study.sensitivity.sobol_indices` gives them) from a design of
    ``base_samples``; ``None`` without a finite total index."""
    finite = {k: v for k, v in (indices or {}).items() if math.isfinite(v["ST"])}
    if not finite:
        return None
    order = sorted(finite, key=lambda k: -finite[k]["ST"])
    top = finite[order[0]]
    second = finite[order[1]] if len(order) > 1 else None
    needed = needed_base_samples(
        base_samples, top["ST"], top["ST_conf"], second["ST"] if second else None, second["ST_conf"] if second else None
    )
    return KeyDecision(
        order[0], top["ST"], top["ST_conf"], order[1] if second else None, second["ST"] if second else None,
        second["ST_conf"] if second else None, base_samples, needed,
    )  # fmt: skip


def decision_cell(indices: dict | None, base_samples: int) -> str:
    """The cell of a set of indices: :meth:`KeyDecision.cell`, ``n/a`` without any."""
    d = decide(indices, base_samples)
    return "n/a" if d is None else d.cell()
