"""The report's opening, "The answer": does Fuzzy-FO-AIC suppress the contact overshoot best of the
six, over the paper's open choices, in plain words.

For each reading of the overshoot (the peak over ``f_d``, the paper's; the peak over the settled
force) and each paper-choices study (the 1-DOF case, the PUMA 560): the share of the independent
samples in which the headline holds (95 % Wilson); the strategy first most often instead (P(first)
of that reading's metric, ties shared, from the study's summary) and by how much (the median over
the samples of Fuzzy-FO-AIC's value minus that strategy's, in percentage points, with a 95 %
bootstrap interval, over the samples in which both runs finished); and what decides it (the key
whose total Sobol index of the headline's outcome stands apart, :mod:`.deciding_key`, with the hold
fraction under its most and least favourable reading), or the base sample that would decide it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..study.stats import bootstrap_ci, wilson_interval
from .claim_readings import READING_NAMES
from .deciding_key import KeyDecision

WHO = "fuzzy-fo-aic"
"""The strategy of the headline."""
UNITS = {
    "overshoot_pct": "percentage points of f_d",
    "overshoot_settled_pct": "percentage points of the settled force",
}
"""The unit of a difference of each overshoot reading."""


def _median_axis(x, axis=-1):
    return np.median(x, axis=axis)


def median_gap(costs: list[dict], metric: str, who: str, other: str, seed: int = 0):
    """``who``'s ``metric`` minus ``other``'s over the samples of ``costs`` in which both are finite
    (both runs finished): ``(median, (low, high), samples)``, the interval a 95 % percentile
    bootstrap (nan for fewer than two samples); ``None`` where no sample has both."""
    d = np.array([c[metric][who] - c[metric][other] for c in costs
                  if math.isfinite(c[metric][who]) and math.isfinite(c[metric][other])])  # fmt: skip
    if d.size == 0:
        return None
    return float(np.median(d)), bootstrap_ci(d, statistic=_median_axis, seed=seed), int(d.size)


def first_instead(first: dict[str, dict], who: str = WHO) -> str:
    """The strategy other than ``who`` with the largest P(first) (the first of equals in ``first``'s order)."""
    others = [s for s in first if s != who]
    return max(others, key=lambda s: first[s]["p"])


@dataclass(frozen=True)
class ReadingAnswer:
    """The headline under one reading of the overshoot, on one study."""

    reading: str
    """The metric read (``overshoot_pct`` or ``overshoot_settled_pct``)."""
    holds: int
    """Independent samples in which the headline holds ..."""
    samples: int
    """... of these."""
    first: dict
    """P(first) of the reading's metric per strategy (``{"p", "ci"}``), the study summary's."""
    gap: tuple | None
    """:func:`median_gap` of Fuzzy-FO-AIC against :func:`first_instead`."""
    decision: KeyDecision | None
    """What decides the headline's outcome (over the whole design); None: it does not vary."""
    design_holds: float
    """The fraction of the whole design's samples in which it holds (0 or 1: it does not vary)."""
    key_readings: tuple = ()
    """The deciding key's readings (``(label, fraction, (low, high), samples)``), most favourable first."""

    @property
    def instead(self) -> str:
        return first_instead(self.first)


@dataclass(frozen=True)
class StudyAnswer:
    """The headline on one study, under each reading."""

    case: str
    """``the 1-DOF case``, ``the PUMA 560``."""
    readings: tuple[ReadingAnswer, ...]


def _pct(p: float) -> str:
    return f"{p:.0%}"


def _ci(lo: float, hi: float) -> str:
    return f"[{lo:.0%}, {hi:.0%}]"


def _holds(a: ReadingAnswer) -> str:
    lo, hi = wilson_interval(a.holds, a.samples)
    return f"the headline holds in {_pct(a.holds / a.samples)} {_ci(lo, hi)} of its {a.samples} independent samples"


def _first(a: ReadingAnswer) -> str:
    """Who is first instead of Fuzzy-FO-AIC (or beside it, or after it), by P(first)."""
    other = a.instead
    p, own = a.first[other], a.first[WHO]
    if p["p"] > own["p"]:
        return (
            f"First instead: `{other}`, first in {_pct(p['p'])} {_ci(*p['ci'])} of the samples (P(first), ties shared; "
            f"Fuzzy-FO-AIC: {_pct(own['p'])})"
        )
    if p["p"] == own["p"]:
        return f"Fuzzy-FO-AIC and `{other}` share first place, each first in {_pct(p['p'])} {_ci(*p['ci'])} (P(first), ties shared)"
    return (
        f"Fuzzy-FO-AIC is first most often, in {_pct(own['p'])} {_ci(*own['ci'])} of the samples (P(first), ties "
        f"shared); next: `{other}`, {_pct(p['p'])} {_ci(*p['ci'])}"
    )


def _instead(a: ReadingAnswer) -> str:
    other = a.instead
    if a.gap is None:
        return _first(a) + f"; no sample in which both `{WHO}` and `{other}` finished, so no gap between them."
    median, (lo, hi), n = a.gap
    interval = f" [{lo:+.1f}, {hi:+.1f}]" if math.isfinite(lo) else ""
    return (
        _first(a) + f"; Fuzzy-FO-AIC's {READING_NAMES[a.reading]} minus `{other}`'s: median {median:+.1f} "
        f"{UNITS[a.reading]}{interval} (95 % bootstrap, over the {n} samples in which both runs finished)."
    )


def _decides(a: ReadingAnswer) -> str:
    if a.decision is None:
        if a.design_holds in (0.0, 1.0):
            state = "none" if a.design_holds == 0.0 else "all"
            return f"What decides it: no varied key moves it (it holds in {state} of the design's samples)."
        return (
            "What decides it: not measured: the outcome is the same in every independent sample (the A and B "
            "rows), so its Sobol indices are undefined; a larger base sample may vary it."
        )
    d = a.decision
    if not d.decided:
        remedy = "not decidable from this variance" if d.needed is None else d.remedy()
        return (
            f"What decides it: undecided: `{d.key}` has the largest total Sobol index of the outcome "
            f"(ST {d.st:.2f} +- {d.half_width:.2f}), but {d.why()}: {remedy}."
        )
    text = f"What decides it: `{d.key}` (total Sobol index of the outcome ST {d.st:.2f} +- {d.half_width:.2f})"
    if len(a.key_readings) >= 2:
        (bl, bf, bci, bn), (wl, wf, wci, wn) = a.key_readings[0], a.key_readings[-1]
        text += (
            f": with `{d.key}` {bl} it holds in {_pct(bf)} {_ci(*bci)} of {bn} samples, "
            f"with {wl} in {_pct(wf)} {_ci(*wci)} of {wn}"
        )
    return text + "."


def answer_section(answers: list[StudyAnswer]) -> str:
    """The opening section (markdown) over each study's :class:`StudyAnswer`."""
    lines = [
        "## The answer\n",
        "Does Fuzzy-FO-AIC suppress the contact overshoot best of the six (the paper's headline)? Checked over "
        "samples of what the paper leaves open (the studies of \"Claims under uncertainty\" below; the shares are "
        "of each study's independent samples, with 95 % Wilson intervals):\n",
    ]
    for reading in ("overshoot_pct", "overshoot_settled_pct"):
        title = READING_NAMES[reading] + (" (the paper's reading)" if reading == "overshoot_pct" else "")
        lines.append(f"**Under the {title}** (`{reading}`):\n")
        for study in answers:
            a = next(r for r in study.readings if r.reading == reading)
            lines.append(f"- On {study.case}, {_holds(a)}. {_instead(a)} {_decides(a)}")
        lines.append("")
    return "\n".join(lines)
