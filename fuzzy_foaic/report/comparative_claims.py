"""The paper's comparative claims (sections 4.2 and 4.3, constant force) as rules over one study
sample's costs, and the two paper-choices studies they are checked on.

A claim is a :class:`ComparativeClaim`: its deciding metric, the strategy it is about, and its rule,
a 0/1 function of one sample's costs (metric -> strategy -> value, a failed run's values +inf).
The 1-DOF claims (:data:`CLAIMS`, :data:`HEADLINE`) are checked on
``scenarios/studies/onedof-paper-choices.toml``, the PUMA 560's (:data:`PUMA_CLAIMS`,
:data:`PUMA_HEADLINE`) on ``puma560-paper-choices.toml`` (:data:`STUDIES`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..study.stats import ranked_value
from .sizes import ReportSize

STUDY_FILE = "studies/onedof-paper-choices.toml"
PUMA_STUDY_FILE = "studies/puma560-paper-choices.toml"
ADAPTIVE = ("io-aic", "fuzzy-io-aic", "fo-aic", "fuzzy-fo-aic")
START_KEYS = ("plant.start_offset_m", "plant.approach", "plant.approach_speed_m_s")
"""The start condition's keys (``docs/conventions.md``, "The start"), varied by both studies."""
TWINS = (("io-ic", "fo-ic"), ("io-aic", "fo-aic"), ("fuzzy-io-aic", "fuzzy-fo-aic"))

Costs = dict[str, dict[str, float]]
"""One sample: metric -> strategy -> value (a missing value is +inf: the worst)."""


def _lowest(c: dict[str, float], group: tuple[str, ...], among: tuple[str, ...] | None = None) -> bool:
    """Every strategy of ``group`` is at or below every other one of ``among`` (default: all): the
    group holds the smallest values, ties with an outsider counting for the group."""
    others = [c[s] for s in (among or tuple(c)) if s not in group]
    return max(c[s] for s in group) <= min(others)


def _highest(c: dict[str, float], group: tuple[str, ...]) -> bool:
    """Every strategy of ``group`` is at or above every other one (ties counting for the group)."""
    return min(c[s] for s in group) >= max(c[s] for s in c if s not in group)


@dataclass(frozen=True)
class ComparativeClaim:
    ref: str
    text: str
    metric: str
    """The deciding metric."""
    strategy: str
    """The strategy the claim is about (whose deciding metric's Sobol indices are shown)."""
    holds: Callable[[Costs], bool]
    rule: str


CLAIMS = (
    ComparativeClaim(
        "4.2", "IO-AIC shows the strongest force overshoot at contact", "overshoot_pct", "io-aic",
        lambda c: _highest(c["overshoot_pct"], ("io-aic",)), "io-aic has the largest overshoot_pct of the six (ties count)",
    ),
    ComparativeClaim(
        "4.2", "FO-IC and Fuzzy-FO-AIC suppress the overshoot best", "overshoot_pct", "fuzzy-fo-aic",
        lambda c: _lowest(c["overshoot_pct"], ("fo-ic", "fuzzy-fo-aic")),
        "the two smallest overshoot_pct are fo-ic and fuzzy-fo-aic (ties count)",
    ),
    ComparativeClaim(
        "4.2", "IO-IC and FO-IC track worst", "rms_error_pct", "io-ic",
        lambda c: _highest(c["rms_error_pct"], ("io-ic", "fo-ic")),
        "the two largest rms_error_pct are io-ic and fo-ic (ties count)",
    ),
    ComparativeClaim(
        "4.2", "the adaptive strategies track best", "rms_error_pct", "fuzzy-fo-aic",
        lambda c: max(c["rms_error_pct"][a] for a in ADAPTIVE) < min(c["rms_error_pct"][s] for s in ("io-ic", "fo-ic")),
        "every adaptive rms_error_pct is below both impedance controllers'",
    ),
    ComparativeClaim(
        "4.2", "FO tools suppress vibration better than IO (each FO law against its IO twin)", "overshoot_pct", "fo-aic",
        lambda c: all(c["overshoot_pct"][f] < c["overshoot_pct"][i] for i, f in TWINS),
        "each FO law overshoots less than its IO twin",
    ),
    ComparativeClaim(
        "4.2", "Fuzzy-FO-AIC has the best overshoot suppression of the adaptive laws", "overshoot_pct", "fuzzy-fo-aic",
        lambda c: _lowest(c["overshoot_pct"], ("fuzzy-fo-aic",), ADAPTIVE),
        "fuzzy-fo-aic has the smallest overshoot_pct of the four adaptive laws (ties count)",
    ),
)
HEADLINE = ComparativeClaim(
    "headline", "Fuzzy-FO-AIC suppresses the contact overshoot best (of all six)", "overshoot_pct", "fuzzy-fo-aic",
    lambda c: _lowest(c["overshoot_pct"], ("fuzzy-fo-aic",)), "fuzzy-fo-aic has the smallest overshoot_pct of the six (ties count)",
)  # fmt: skip

PUMA_ADAPTIVE = ("io-aic", "fuzzy-io-aic", "fuzzy-fo-aic")
PUMA_CLAIMS = (
    ComparativeClaim(
        "4.3", "IO-AIC overshoots strongly; Fuzzy-FO-AIC almost not at all (PUMA)", "overshoot_pct", "fuzzy-fo-aic",
        lambda c: c["overshoot_pct"]["io-aic"] > 20.0 and c["overshoot_pct"]["fuzzy-fo-aic"] < 5.0,
        "io-aic > 20 % and fuzzy-fo-aic < 5 % overshoot_pct",
    ),
    ComparativeClaim(
        "4.3", "IO-IC tracks worse than IO-AIC, Fuzzy-IO-AIC and Fuzzy-FO-AIC (PUMA, ~10.5 % against ~7 %)",
        "rms_error_pct", "io-ic",
        lambda c: all(c["rms_error_pct"][a] < c["rms_error_pct"]["io-ic"] for a in PUMA_ADAPTIVE),
        "the order: each of the three adaptive rms_error_pct below io-ic's",
    ),
)
PUMA_HEADLINE = ComparativeClaim(
    "headline", "Fuzzy-FO-AIC suppresses the contact overshoot best (of all six, PUMA)", "overshoot_pct",
    "fuzzy-fo-aic", lambda c: _lowest(c["overshoot_pct"], ("fuzzy-fo-aic",)),
    "fuzzy-fo-aic has the smallest overshoot_pct of the six (ties count)",
)  # fmt: skip


def sample_costs(rows: list[dict], strategies: list[str], metrics: tuple[str, ...]) -> list[Costs]:
    """Per sample (in sample order): metric -> strategy -> value; missing values and every value
    of a failed run (``failed``: stopped early, its metrics cover only the part it reached) as +inf."""
    by = {(r["sample"], r["strategy"]): r for r in rows}
    n = 1 + max(r["sample"] for r in rows)
    out = []
    for i in range(n):
        values = {m: {s: ranked_value(by[(i, s)], m) for s in strategies} for m in metrics}
        out.append({m: {s: math.inf if v is None else float(v) for s, v in vs.items()} for m, vs in values.items()})
    return out


def outcomes(claim: ComparativeClaim, costs: list[Costs]) -> np.ndarray:
    """The claim's 0/1 outcome in each sample."""
    return np.array([1.0 if claim.holds(c) else 0.0 for c in costs])


def affected(key: str) -> tuple[str, ...]:
    """The built-in strategies a varied key acts on (the plant, surface and sensor: all six)."""
    if key.startswith("strategy.impedance.stiffness"):
        return ("io-ic", "fo-ic")  # k_d: the adaptive laws have none
    if key.startswith("strategy.fuzzy."):
        return ("fuzzy-io-aic", "fuzzy-fo-aic")
    if key.startswith("strategy.fractional."):
        return ("fo-ic", "fo-aic", "fuzzy-fo-aic")
    if key.startswith("strategy.adaptive."):
        return ADAPTIVE
    return ("io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic")


@dataclass(frozen=True)
class StudyClaims:
    """One study of the section and the claims checked on it."""

    file: str
    """The study file, in ``scenarios/``."""
    plant: str
    """The section's heading: the plant, the paper's section, the force."""
    kind: str
    """``onedof`` or ``puma560``: which base sample of a :class:`~.sizes.ReportSize` it runs, what a
    run costs, and its figures' names."""
    case: str
    """The plant as a sentence names it (``the 1-DOF case``)."""
    claims: tuple[ComparativeClaim, ...]
    headline: ComparativeClaim

    def samples(self, size: ReportSize) -> int:
        """The base sample of this study in a report of ``size``."""
        return size.onedof_samples if self.kind == "onedof" else size.puma_samples


STUDIES = (
    StudyClaims(STUDY_FILE, "1-DOF, section 4.2, constant force", "onedof", "the 1-DOF case", CLAIMS, HEADLINE),
    StudyClaims(PUMA_STUDY_FILE, "PUMA 560, section 4.3, constant force", "puma560", "the PUMA 560", PUMA_CLAIMS,
                PUMA_HEADLINE),
)  # fmt: skip
