"""The report's "claims under uncertainty": the paper's comparative claims over the studies of what
the paper leaves open (``scenarios/studies/onedof-paper-choices.toml`` and
``puma560-paper-choices.toml``; the claims in :mod:`.comparative_claims`).

For each claim that compares strategies (sections 4.2 and 4.3, constant force): the fraction of the
study's independent samples in which it holds, with a 95 % Wilson interval, and the varied key that
decides it (:mod:`.deciding_key`), both of the claim's 0/1 outcome (whether it holds) and of its
deciding metric, or "undecided" with the base sample that would decide it; a decided outcome links
to its figure (:mod:`.claim_figures`). The headline question, "does Fuzzy-FO-AIC suppress the
contact overshoot best?", gets the fraction and the readings of the paper (values of the varied
keys) under which it holds, and each study's :class:`~.answer.StudyAnswer` for the report's opening.

The studies' base samples are the report size's (:mod:`.sizes`: 256 and 256 in ``make report``);
their stages are reused where finished (:mod:`.stage_reuse`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..assets import scenarios_dir
from ..study import load_study, write_summary
from ..study.execute import Plan, Row, run_row
from ..study.sampler import independent_rows
from ..study.sensitivity import sobol_indices
from ..study.spec import Study
from ..study.stats import wilson_interval
from .answer import WHO, ReadingAnswer, StudyAnswer, first_instead, median_gap
from .claim_figures import FRACTIONS_FIGURE, claim_figure_name, fractions_figure, linked_cell
from .claim_readings import (
    READINGS,
    best_pair,
    counterfactual,
    counterfactual_line,
    fraction_cells,
    holds_at_defaults,
    outcomes_by_reading,
    readings,
    steady_state_lead,
)
from .comparative_claims import START_KEYS, STUDIES, ComparativeClaim, StudyClaims, affected, sample_costs
from .deciding_key import HALF_WIDTH, decide, decision_cell
from .sizes import COSTS, FULL, SHORT_RUNS, ReportSize, study_s
from .stage_reuse import study_stage


@dataclass(frozen=True)
class StudyData:
    """One finished study of the section and what its tables read."""

    sc: StudyClaims
    study: Study
    """The study as run (at the report's size)."""
    file_samples: int
    """The study file's own base sample."""
    plan: Plan
    summary: dict
    out: Path
    names: list[str]
    costs: list[dict]
    """Every sample's costs (:func:`~.comparative_claims.sample_costs`)."""
    base: list[int]
    """The independent samples (the Saltelli design's A and B rows)."""
    defaults: dict
    """The costs of the base scenario's runs (one per strategy)."""

    @property
    def samples(self) -> int:
        return self.study.params.samples

    @property
    def values(self) -> list[dict]:
        """The varied keys' values in each independent sample."""
        return [self.plan.samples[i].values for i in self.base]

    @property
    def independent(self) -> list[dict]:
        return [self.costs[i] for i in self.base]


def study_runs(size: ReportSize) -> dict[str, int]:
    """The runs of each study (plant -> runs) in a report of ``size``: a Saltelli design of base
    sample N has N (D + 2) samples for D varied keys, each run by every strategy (no run made)."""
    out = {}
    for sc in STUDIES:
        study = load_study(scenarios_dir() / sc.file, samples=sc.samples(size))
        out[sc.kind] = sc.samples(size) * (len(study.vary) + 2) * len(study.strategies)
    return out


def uncertainty_section(rep, jobs: int) -> list[StudyAnswer]:
    """Run the paper-choices studies at the report's size, add the section and its figures to ``rep``;
    return each study's answer to the headline (for the report's opening)."""
    rep.text(_intro(rep.size))
    fractions, answers = [], []
    for sc in STUDIES:
        data = _gather(rep, sc, jobs)
        block, answer = _study_block(rep, data)
        fractions += block
        answers.append(answer)
    n = sorted({f[4] for f in fractions})
    rep.figure(fractions_figure(fractions), FRACTIONS_FIGURE,
               "Fraction of the paper-choices samples in which each comparative claim holds (95 % Wilson; "
               f"{' / '.join(str(k) for k in n)} independent samples)")  # fmt: skip
    return answers


def _intro(size: ReportSize) -> str:
    sizes = (
        f"This report runs them at base samples {size.onedof_samples} (1-DOF) and {size.puma_samples} (PUMA 560)"
        + ("." if size == FULL else f"; the full report (`{FULL.command}`) at {FULL.onedof_samples} and "
           f"{FULL.puma_samples}, so its indices are narrower and more orderings are decided.")
    )  # fmt: skip
    return (
        "## Claims under uncertainty\n\n"
        "The paper's comparative claims over samples of what it does not state: the studies "
        + " and ".join(f"`scenarios/{sc.file}`" for sc in STUDIES)
        + " (Saltelli designs, every strategy on the same samples and seeds). For each claim: the fraction of the "
        "design's independent samples (its A and B rows) in which it holds (95 % Wilson interval), and the varied "
        "key that decides it, by the total Sobol index (ST, with its bootstrap 95 % half-width) of the claim's 0/1 "
        "outcome (whether it holds) and of its deciding metric's ranks. A key is named as deciding only where its "
        f"interval lies wholly above the runner-up's and its half-width is below {HALF_WIDTH:g}; otherwise the cell "
        "says \"undecided\" and gives the base sample that the observed variance says would decide it (half-widths "
        "shrink as 1/sqrt(N)), or that none would. A decided outcome links to its figure: the hold fraction within "
        f"each level of the deciding key. {sizes} Every overshoot claim is "
        "checked under both readings of the overshoot, side by side (`docs/conventions.md`): the peak over f_d "
        "(`overshoot_pct`, the paper's) and the peak over the force the run settles to at the contact stage's "
        "end (`overshoot_settled_pct`); each claim that fails at the defaults gets its counterfactual. The "
        "start condition (`plant.start_offset_m`, `plant.approach`, `plant.approach_speed_m_s`) is among the "
        "varied keys."
        + (" **Reduced report**: a few samples of short runs, a smoke test; these fractions are not the "
           "studies'." if size.short_runs else "")
        + "\n"
    )  # fmt: skip


def _gather(rep, sc: StudyClaims, jobs: int) -> StudyData:
    """Run (or read back) the study of ``sc`` at the report's size and read its table."""
    path = scenarios_dir() / sc.file
    study = load_study(path, samples=sc.samples(rep.size), overrides=SHORT_RUNS if rep.short_runs else None)
    out = Path(rep.out_dir) / f"study-{study.name}"
    out.mkdir(parents=True, exist_ok=True)
    costs = COSTS[rep.short_runs]
    plan, table = study_stage(rep, study, out, jobs, lambda runs: study_s(costs, sc.kind, runs, jobs))
    summary = write_summary(out, plan, table)
    names = list(plan.strategies)
    metrics = tuple(sorted({c.metric for c in (*sc.claims, sc.headline)} | set(READINGS)))
    every = sample_costs(table.to_pylist(), names, metrics)
    defaults = sample_costs(
        [run_row(Row(0, name, spec, study.scenario)) for name, spec in zip(plan.strategies, plan.specs)], names, metrics
    )[0]  # the base scenario's runs: the defaults a failing claim's counterfactual moves from
    base = independent_rows(study.params.sampler, len(every), len(study.vary))
    return StudyData(sc, study, load_study(path).params.samples, plan, summary, out, names, every, base, defaults)


def _study_block(rep, d: StudyData) -> tuple[list[tuple], StudyAnswer]:
    """The study's subsection: its claims table, counterfactuals, the headline by reading."""
    rows, fractions, failing = _claims_table(rep, d)
    lines = _intro_lines(d) + rows + _counterfactual_lines(d, failing) + _headline_lines(d)
    lines += _winners_and_failures(d)
    rep.text("\n".join(lines))
    return fractions, _answer(d)


def _intro_lines(d: StudyData) -> list[str]:
    study, sc = d.study, d.sc
    return [
        f"### {sc.plant}: `scenarios/{sc.file}`\n",
        f"Base sample {d.samples}, {len(study.vary)} varied keys, {len(d.costs)} samples, {len(d.base)} of them "
        f"independent (each claim's fraction rests on those {len(d.base)}). The study file's own size: base sample "
        f"{d.file_samples} (`fuzzy-foaic study {study.name}`). This study's summary (every statistic, P(first), win "
        f"rates, profiles, Sobol bar charts): [`{d.out.name}/summary.md`]({d.out.name}/summary.md). Varied: "
        + ", ".join(f"`{v.key}`" for v in study.vary)
        + ".\n",
        "An overshoot claim is checked under both readings, side by side: the peak over f_d (`overshoot_pct`, the "
        "paper's) and the peak over the force the run settles to at the contact stage's end "
        "(`overshoot_settled_pct`). \"at defaults\": on the base scenario's runs.\n",
        "| section | claim | holds in (peak over f_d) | 95 % Wilson | holds in (peak over settled) | 95 % Wilson "
        "| at defaults | decides the outcome (ST) | decides the metric (ST) | rule |",
        "|---|---|---:|---|---:|---|---|---|---|---|",
    ]


def _claims_table(rep, d: StudyData) -> tuple[list[str], list[tuple], list[tuple]]:
    """The table's rows, each claim's ``(claim, fraction, low, high, n)`` and the claims failing at the defaults."""
    lines, fractions, failing = [], [], []
    n = len(d.base)
    for row, claim in enumerate((*d.sc.claims, d.sc.headline), 1):
        by = outcomes_by_reading(claim, d.costs)
        held = by["overshoot_pct"][d.base]
        lo, hi = wilson_interval(float(held.sum()), n)
        fractions.append((claim, float(held.mean()), lo, hi, n))
        decides = _outcome_cell(rep, d, claim, by["overshoot_pct"], row)
        metric_idx = (d.summary.get("sobol") or {}).get(claim.metric, {}).get(claim.strategy)
        settled = by.get("overshoot_settled_pct")
        second = fraction_cells(settled[d.base]) if settled is not None else ("-", "(not an overshoot claim)")
        at = holds_at_defaults(claim, d.defaults)
        at_cell = " / ".join("holds" if at[r] else "fails" for r in READINGS if r in at)
        failing += [(claim, r, by[r][d.base]) for r in at if not at[r]]
        lines.append(
            f"| {claim.ref} | {claim.text} | {held.mean():.0%} | [{lo:.0%}, {hi:.0%}] | {second[0]} | {second[1]} "
            f"| {at_cell} | {decides} | {claim.metric} of {claim.strategy}: {decision_cell(metric_idx, d.samples)} "
            f"| {claim.rule} |"
        )
    return lines + [""], fractions, failing


def _outcome_cell(rep, d: StudyData, claim: ComparativeClaim, every: np.ndarray, row: int) -> str:
    """The "decides the outcome" cell: the deciding key linked to its figure, or why there is none."""
    indices = sobol_indices(d.study.keys, every.tolist(), seed=d.study.params.seed)
    if not indices:
        return "n/a (never holds)" if every.sum() == 0 else ("n/a (always holds)" if every.all() else "n/a (constant over the A and B rows)")
    decision = decide(indices, d.samples)
    if decision is None or not decision.decided:
        return decision_cell(indices, d.samples)
    dist = next(v for v in d.study.vary if v.key == decision.key)
    drawn = [v[decision.key] for v in d.values]
    return linked_cell(rep, decision, dist, drawn, every[d.base], claim.text, claim_figure_name(d.sc.kind, row))


def _counterfactual_lines(d: StudyData, failing: list[tuple]) -> list[str]:
    lines = [
        "**Counterfactuals** (each claim that fails at the defaults, under each reading: the smallest change of the "
        "paper's open choices, one key moved away from its default's reading, else two, under which it holds in at "
        "least half of the samples):\n"
    ]
    lines += [counterfactual_line(c, r, counterfactual(d.study, d.values, h)) for c, r, h in failing] or ["- none fails."]
    return lines + [""]


def _fraction(held: np.ndarray) -> tuple[float, float, float]:
    lo, hi = wilson_interval(float(held.sum()), len(held))
    return float(held.mean()), lo, hi


def _headline_lines(d: StudyData) -> list[str]:
    """The headline's fractions under both readings and by reading of the open choices."""
    by = outcomes_by_reading(d.sc.headline, d.costs)
    fr, lo, hi = _fraction(by["overshoot_pct"][d.base])
    sfr, slo, shi = _fraction(by["overshoot_settled_pct"][d.base])
    lines = [
        f"**Does Fuzzy-FO-AIC suppress the contact overshoot best ({d.sc.plant.split(',')[0]})?** It has the smallest "
        f"peak over f_d of the six in {fr:.0%} of the samples (95 % Wilson interval {lo:.0%}-{hi:.0%}), and the "
        f"smallest peak over its settled force in {sfr:.0%} ({slo:.0%}-{shi:.0%}). By reading "
        "of the paper (the hold fraction within each value, or half of the range, of each varied key; both readings):\n",
        "| varied key | reading | holds in (peak over f_d) | 95 % Wilson | holds in (peak over settled) | 95 % Wilson "
        "| samples |\n|---|---|---:|---|---:|---|---:|",
    ]
    table_rows = readings(d.study, d.values, by["overshoot_pct"][d.base])
    settled_rows = readings(d.study, d.values, by["overshoot_settled_pct"][d.base])
    for (key, label, frac, (wlo, whi), cnt), (_, _, sf, (sl, sh), _) in zip(table_rows, settled_rows):
        cells = [("-", "-") if math.isnan(f) else (f"{f:.0%}", f"[{a:.0%}, {b:.0%}]") for f, a, b in ((frac, wlo, whi), (sf, sl, sh))]
        lines.append(f"| `{key}` | {label} | {cells[0][0]} | {cells[0][1]} | {cells[1][0]} | {cells[1][1]} | {cnt} |")
    start = [(a, b) for a, b in zip(table_rows, settled_rows) if a[0] in START_KEYS and not math.isnan(a[2])]
    if start:
        lines.append(
            "\nWhat the start condition does to the headline (peak over f_d / peak over the settled force): "
            + "; ".join(f"`{a[0]}` {a[1]}: {a[2]:.0%} / {b[2]:.0%} ({a[4]} samples)" for a, b in start)
            + ".\n"
        )
    return lines + ["", _where_it_holds(d, by["overshoot_pct"], table_rows)]


def _winners(first: dict, names: list[str]) -> str:
    return ", ".join(f"{s} {first[s]['p']:.0%}" for s in sorted(names, key=lambda s: -first[s]["p"]) if first[s]["p"] > 0)


def _where_it_holds(d: StudyData, every: np.ndarray, table_rows: list) -> str:
    """Where the headline holds most often and never, what its top key acts on, who is first instead."""
    headline = every[d.base]
    metric = d.sc.headline.metric
    winners = _winners(d.summary["ranking"][metric]["first"], d.names)
    if not headline.any():
        return (
            f"On the peak over f_d it holds in none of the {len(d.base)} samples, under every reading of the open "
            f"choices. The smallest {metric} of the six belongs to (P(first), ties shared): {winners}.\n"
        )
    ranked = sorted((r for r in table_rows if not math.isnan(r[2])), key=lambda r: -r[2])
    best = ", ".join(f"`{k}` {lab}: {frac:.0%} [{wlo:.0%}, {whi:.0%}]" for k, lab, frac, (wlo, whi), _ in ranked[:3])
    never = [f"`{k}` {lab} ({frac:.0%})" for k, lab, frac, (_, whi), _ in ranked if whi < 0.1]
    pair = best_pair(d.study, d.values, headline)
    return (
        f"Readings under which it holds most often, one key at a time: {best}. "
        + (f"Both `{pair[0]}` {pair[1]} and `{pair[2]}` {pair[3]}: it holds in {pair[4]:.0%} of those {pair[6]} "
           f"samples [{pair[5][0]:.0%}, {pair[5][1]:.0%}]. " if pair else "")
        + "It (almost) never holds (Wilson upper bound below 10 %) with "
        + (", ".join(never) if never else "no single reading")
        + ". "
        + _acts_on(sobol_indices(d.study.keys, every.tolist(), seed=d.study.params.seed), d.samples)
        + f" The smallest {metric} of the six belongs to (P(first), ties shared): {winners}.\n"
    )  # fmt: skip


def _acts_on(indices: dict | None, samples: int) -> str:
    """Whether the key with the largest total index of the outcome acts on Fuzzy-FO-AIC itself (and
    whether that key is told apart from the runner-up, :mod:`.deciding_key`)."""
    d = decide(indices, samples)
    if d is None:
        return ""
    users = affected(d.key)
    told = "" if d.decided else " (not told apart from the others at this size: see the table)"
    if WHO not in users:
        return (
            f"The key with the largest total index of the outcome, `{d.key}`{told}, acts only on {', '.join(users)}: "
            "whether the claim holds hangs on how a competitor is tuned, not on Fuzzy-FO-AIC."
        )
    return f"The key with the largest total index of the outcome is `{d.key}`{told}, which acts on Fuzzy-FO-AIC itself."


def _winners_and_failures(d: StudyData) -> list[str]:
    lines = []
    settled_first = d.summary["ranking"].get("overshoot_settled_pct", {}).get("first")
    if settled_first:
        lines.append(
            "The smallest peak over the settled force belongs to (P(first), ties shared): "
            + _winners(settled_first, d.names) + ".\n"
        )  # fmt: skip
    lines.append(steady_state_lead(d.study, d.values, d.independent))
    failures = d.summary["failures"]
    lines.append(
        "Failed runs (unstable, no contact, or contact lost in tracking) rank last on every metric: "
        + ", ".join(f"{s} {failures[s]['failed']}/{failures[s]['n']}" for s in d.names)
        + ".\n"
    )
    return lines


def _answer(d: StudyData) -> StudyAnswer:
    """The headline on this study under each reading, for the report's opening (:mod:`.answer`)."""
    by = outcomes_by_reading(d.sc.headline, d.costs)
    out = []
    for reading in READINGS:
        every = by[reading]
        held = every[d.base]
        first = d.summary["ranking"][reading]["first"]
        decision = decide(sobol_indices(d.study.keys, every.tolist(), seed=d.study.params.seed), d.samples)
        key_rows = ()
        if decision is not None and decision.decided:
            rows = [r for r in readings(d.study, d.values, held) if r[0] == decision.key and r[4] > 0]
            key_rows = tuple((lab, frac, ci, cnt) for _, lab, frac, ci, cnt in sorted(rows, key=lambda r: -r[2]))
        instead = first_instead(first)
        out.append(ReadingAnswer(
            reading, int(held.sum()), len(held), first, median_gap(d.independent, reading, WHO, instead, seed=d.study.params.seed),
            decision, float(every.mean()), key_rows,
        ))  # fmt: skip
    return StudyAnswer(d.sc.case, tuple(out))
