"""The claims table's two overshoot readings, the counterfactual of each failing claim, and where
FO-IC's overshoot lead is its steady-state error (the report's "Claims under uncertainty").

Every comparative overshoot claim is checked under both readings of "overshoot", side by side:
``overshoot_pct`` (the peak over the desired force, the paper's reading) and
``overshoot_settled_pct`` (the peak over the force the run settles to at the contact stage's end,
the textbook step-response reading; ``docs/conventions.md``). The claim's rule is the same; only
the metric it reads changes. A law that settles below ``f_d`` (FO-IC and IO-IC: their
steady-state error) has a small peak over ``f_d`` partly because of that error; the second reading
does not credit it.

A claim that fails at the defaults (the study's base scenario, every strategy run once on it)
gets a counterfactual from the study's samples: the smallest change of the paper's open choices
(one varied key moved to a reading away from its default, else two) under which it holds in at
least half of the samples, with the fraction, its Wilson interval and the sample count.

The headline's hold fraction within each reading (:func:`readings`) and the pair of readings under
which it holds most often (:func:`best_pair`) come from the same groups of samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..study.spec import toml_repr
from ..study.stats import wilson_interval

READINGS = ("overshoot_pct", "overshoot_settled_pct")
"""The two overshoot readings: the peak over ``f_d``; the peak over the settled force."""
READING_NAMES = {"overshoot_pct": "peak over f_d", "overshoot_settled_pct": "peak over the settled force"}
MIN_SAMPLES = 8
"""Fewest samples a reading (or a pair of readings) needs to count in a counterfactual."""
HOLDS = 0.5
"""A counterfactual makes the claim hold in at least this fraction of its samples."""


def reads_overshoot(claim) -> bool:
    """The claim's deciding metric is the overshoot (it has two readings)."""
    return claim.metric == "overshoot_pct"


def under_reading(costs: list[dict], reading: str) -> list[dict]:
    """``costs`` (per sample: metric -> strategy -> value) with ``overshoot_pct`` read as ``reading``:
    the claims' rules, written over ``overshoot_pct``, then judge the other reading."""
    if reading == "overshoot_pct":
        return costs
    return [{**c, "overshoot_pct": c[reading]} for c in costs]


def outcomes_by_reading(claim, costs: list[dict]) -> dict[str, np.ndarray]:
    """The claim's 0/1 outcome per sample under each reading (one entry, ``overshoot_pct``, for a
    claim that does not read the overshoot)."""
    readings = READINGS if reads_overshoot(claim) else READINGS[:1]
    return {r: np.array([1.0 if claim.holds(c) else 0.0 for c in under_reading(costs, r)]) for r in readings}


def default_value(scenario, key: str):
    """The base scenario's value of a dotted key (``plant.kp``: ``scenario.plant.kp``), ``None``
    when it has none."""
    node = scenario
    for part in key.split("."):
        if not hasattr(node, part):
            return None
        node = getattr(node, part)
    return node


def reading_groups(study, values: Sequence[dict]) -> list[tuple[str, str, np.ndarray, bool]]:
    """Each "reading" of the paper's open choices: every choice of a choice key, and the lower and
    upper half of a numeric key's range, as ``(key, label, mask over the samples, holds the base
    scenario's value)``."""
    out = []
    for d in study.vary:
        vals = [v[d.key] for v in values]
        default = default_value(study.scenario, d.key)
        if d.kind == "choice":
            for opt in d.args:
                out.append((d.key, f"= {toml_repr(opt)}", np.array([x == opt for x in vals], dtype=bool), default == opt))
        else:
            mid = d.value(0.5)
            number = isinstance(default, (int, float)) and not isinstance(default, bool)
            out.append((d.key, f"<= {mid:.4g}", np.array([x <= mid for x in vals], dtype=bool), number and default <= mid))
            out.append((d.key, f"> {mid:.4g}", np.array([x > mid for x in vals], dtype=bool), number and default > mid))
    return out


def counterfactual(study, values: Sequence[dict], held: np.ndarray, min_samples: int = MIN_SAMPLES):
    """The smallest change of the open choices under which the claim holds (``held``: its 0/1
    outcome over ``values``' samples): one key moved to a reading that excludes its default, else
    two keys; among changes of one size the one with the highest Wilson lower bound of at least
    :data:`HOLDS`. ``(changes, fraction, (lo, hi), n, holds)``: ``changes`` a list of ``(key,
    label)``; ``holds`` False when no change of one or two keys reaches :data:`HOLDS` (then the most
    favourable change of one or two keys, by its lower bound); ``None`` without any reading of
    ``min_samples`` samples."""
    held = np.asarray(held, dtype=float)
    moved = [(k, lab, m) for k, lab, m, at_default in reading_groups(study, values) if not at_default]
    candidates = []
    for size, combos in ((1, [[g] for g in moved]),
                         (2, [[a, b] for i, a in enumerate(moved) for b in moved[i + 1:] if a[0] != b[0]])):  # fmt: skip
        for combo in combos:
            mask = np.logical_and.reduce([m for _, _, m in combo])
            n = int(mask.sum())
            if n < min_samples:
                continue
            k = float(held[mask].sum())
            lo, hi = wilson_interval(k, n)
            candidates.append((size, [(key, lab) for key, lab, _ in combo], k / n, (lo, hi), n))
    if not candidates:
        return None
    for size in (1, 2):
        ok = [c for c in candidates if c[0] == size and c[2] >= HOLDS]
        if ok:
            best = max(ok, key=lambda c: (c[3][0], c[2]))
            return best[1], best[2], best[3], best[4], True
    best = max(candidates, key=lambda c: (c[3][0], c[2], -c[0]))
    return best[1], best[2], best[3], best[4], False


def _changes(changes) -> str:
    return " and ".join(f"`{k}` {lab}" for k, lab in changes)


def counterfactual_line(claim, reading: str, cf) -> str:
    """One line for a claim that fails at the defaults under ``reading``: its counterfactual."""
    head = f"- *{claim.text}* ({READING_NAMES[reading]}): fails at the defaults; "
    if cf is None:
        return head + "no reading of the open choices has enough samples for a counterfactual."
    changes, frac, (lo, hi), n, holds = cf
    if holds:
        return head + f"holds with {_changes(changes)}: in {frac:.0%} [{lo:.0%}, {hi:.0%}] of those {n} samples."
    return (
        head + f"no change of one or two open choices makes it hold in half the samples; the closest, "
        f"{_changes(changes)}: {frac:.0%} [{lo:.0%}, {hi:.0%}] of {n} samples."
    )


def holds_at_defaults(claim, default_costs: dict) -> dict[str, bool]:
    """Whether the claim holds on the base scenario's runs (one cost sample), per reading."""
    return {r: bool(v[0]) for r, v in outcomes_by_reading(claim, [default_costs]).items()}


def fraction_cells(held: np.ndarray) -> tuple[str, str]:
    """``("62%", "[40%, 80%]")`` of a 0/1 outcome over the independent samples."""
    n = len(held)
    lo, hi = wilson_interval(float(held.sum()), n)
    if not n:
        return "-", "-"
    return f"{held.mean():.0%}", f"[{lo:.0%}, {hi:.0%}]"


def _smallest(c: dict[str, float], who: str) -> bool:
    return c[who] <= min(v for s, v in c.items() if s != who)


def steady_state_lead(study, values: Sequence[dict], costs: list[dict], who: str = "fo-ic",
                      min_samples: int = MIN_SAMPLES) -> str:  # fmt: skip
    """Where ``who``'s overshoot lead comes from its steady-state error: the samples in which it has
    the smallest peak over ``f_d`` of all strategies but not the smallest peak over its own settled
    force (its peak is small because it settles below ``f_d``), and the readings of the open
    choices in which that happens most often. ``costs`` over the independent samples (``values``')."""
    if not costs or who not in costs[0]["overshoot_pct"]:
        return ""
    lead = np.array([_smallest(c["overshoot_pct"], who) for c in costs])
    settled = np.array([_smallest(c["overshoot_settled_pct"], who) for c in costs])
    from_error = lead & ~settled
    n = len(costs)
    text = (
        f"**Where {who.upper()}'s overshoot lead is its steady-state error.** {who} has the smallest peak over "
        f"f_d of the strategies in {lead.mean():.0%} of the {n} samples and the smallest peak over its settled force "
        f"in {settled.mean():.0%}; in {from_error.mean():.0%} (of the samples; "
        f"{from_error.sum() / lead.sum() if lead.any() else 0.0:.0%} of its leads) it leads on the first reading only: "
        "there its small peak over f_d is its settling below f_d, not a damped transient."
    )
    if not from_error.any():
        return text + " That never happens here.\n"
    rows = []
    for key, label, mask, _ in reading_groups(study, values):
        m = int(mask.sum())
        if m >= min_samples:
            k = float(from_error[mask].sum())
            lo, hi = wilson_interval(k, m)
            rows.append((k / m, lo, hi, m, key, label))
    if not rows:
        return text + f" (No reading of the open choices has {min_samples} samples to say where.)\n"
    rows.sort(key=lambda r: (-r[1], -r[0]))
    top = "; ".join(f"`{key}` {label}: {f:.0%} [{lo:.0%}, {hi:.0%}] of {m}" for f, lo, hi, m, key, label in rows[:3])
    return text + f" It happens most often with {top}.\n"


def readings(study, samples_values: list[dict], held: np.ndarray) -> list[tuple[str, str, float, tuple, int]]:
    """The claim's hold fraction in each "reading": each choice of a choice key, and the lower and
    upper half of a numeric key's range. Rows ``(key, reading, fraction, Wilson interval, n)``."""
    out = []
    for d in study.vary:
        vals = [v[d.key] for v in samples_values]
        if d.kind == "choice":
            groups = [(f"= {toml_repr(opt)}", [x == opt for x in vals]) for opt in d.args]
        else:
            mid = d.value(0.5)
            groups = [(f"<= {mid:.4g} (lower half)", [x <= mid for x in vals]), (f"> {mid:.4g} (upper half)", [x > mid for x in vals])]
        for label, mask in groups:
            m = np.array(mask, dtype=bool)
            n = int(m.sum())
            k = float(held[m].sum()) if n else 0.0
            out.append((d.key, label, k / n if n else math.nan, wilson_interval(k, n), n))
    return out


def best_pair(study, samples_values: list[dict], held: np.ndarray, min_samples: int = 8):
    """The two readings of two different keys under which the claim holds most often (at least
    ``min_samples`` samples): ``(key1, reading1, key2, reading2, fraction, Wilson interval, n)``."""
    groups = []
    for d in study.vary:
        vals = [v[d.key] for v in samples_values]
        if d.kind == "choice":
            groups += [(d.key, f"= {toml_repr(o)}", np.array([x == o for x in vals])) for o in d.args]
        else:
            mid = d.value(0.5)
            groups += [(d.key, f"<= {mid:.4g}", np.array([x <= mid for x in vals])),
                       (d.key, f"> {mid:.4g}", np.array([x > mid for x in vals]))]  # fmt: skip
    best = None
    for i, (k1, l1, m1) in enumerate(groups):
        for k2, l2, m2 in groups[i + 1 :]:
            if k1 == k2:
                continue
            m = m1 & m2
            cnt = int(m.sum())
            if cnt < min_samples:
                continue
            frac = float(held[m].mean())
            if best is None or frac > best[4]:
                best = (k1, l1, k2, l2, frac, wilson_interval(float(held[m].sum()), cnt), cnt)
    return best
