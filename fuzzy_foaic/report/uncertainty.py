"""The report's "claims under uncertainty": the paper's comparative claims over the studies of what
the paper leaves open (``scenarios/studies/onedof-paper-choices.toml`` and
``puma560-paper-choices.toml``).

For each claim that compares strategies (sections 4.2 and 4.3, constant force): the
fraction of the study's samples in which it holds, with a 95 % Wilson interval, and the varied
key with the largest total Sobol index, both of the claim's 0/1 outcome (what decides whether
it holds) and of its deciding metric. The headline question, "does Fuzzy-FO-AIC suppress the
contact overshoot best?", gets the fraction and the readings of the paper (values of the
varied keys) under which it holds.

``make report`` runs the studies with reduced base samples (:data:`REPORT_SAMPLES`,
:data:`PUMA_REPORT_SAMPLES`: minutes on 2 cores); the full ones are ``fuzzy-foaic study
onedof-paper-choices`` and ``fuzzy-foaic study puma560-paper-choices``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..assets import scenarios_dir
from ..study import load_study, write_summary
from ..study.execute import run_row
from ..study.plan import Row
from ..study.sampler import independent_rows
from ..study.sensitivity import sobol_indices
from ..study.spec import toml_repr
from ..study.stats import ranked_value, wilson_interval
from .readings import (
    READINGS,
    counterfactual,
    counterfactual_line,
    decided,
    fraction_cells,
    holds_at_defaults,
    outcomes_by_reading,
    steady_state_lead,
)
from .reuse import study_stage

STUDY_FILE = "studies/onedof-paper-choices.toml"
REPORT_SAMPLES = 32
"""Base sample of the Saltelli design in ``make report``: 32 x 16 = 512 samples x 6 strategies
(64 of them independent: the A and B rows). Kept at 32 (issue 25): the full-size studies (256
independent samples each) would take about an hour on an idle 2-core machine with the batched
engine (README, "The reproduction report"), far over the report's 15 minutes."""
REDUCED_SAMPLES = 2
"""... and in ``fuzzy-foaic report --reduced`` (a smoke test: 26 samples of short runs)."""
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


PUMA_STUDY_FILE = "studies/puma560-paper-choices.toml"
PUMA_REPORT_SAMPLES = 16
"""Base sample of the PUMA study in ``make report``: 16 x 15 = 240 samples x 6 strategies (kept, as
:data:`REPORT_SAMPLES`)."""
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


def _top_key(indices: dict | None) -> str:
    """The key with the largest total index, its ST and 95 % half-width, and "ordering undecided"
    where the half-width is 0.1 or more or the runner-up's interval reaches it."""
    return decided(indices, lambda key, i: f"`{key}` (ST {i['ST']:.2f} +- {i['ST_conf']:.2f})")


def _fraction(held: np.ndarray) -> tuple[float, float, float]:
    lo, hi = wilson_interval(float(held.sum()), len(held))
    return float(held.mean()), lo, hi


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


def _decider_sentence(indices: dict | None) -> str:
    finite = {k: v for k, v in (indices or {}).items() if math.isfinite(v["ST"])}
    if not finite:
        return ""
    key = max(finite, key=lambda k: finite[k]["ST"])
    users = affected(key)
    if "fuzzy-fo-aic" not in users:
        return (
            f"The key with the largest total index of the outcome, `{key}`, acts only on {', '.join(users)}: "
            "whether the claim holds hangs on how a competitor is tuned, not on Fuzzy-FO-AIC."
        )
    return f"The key with the largest total index of the outcome is `{key}`, which acts on Fuzzy-FO-AIC itself."


@dataclass(frozen=True)
class StudyClaims:
    """One study of the section and the claims checked on it."""

    file: str
    """The study file, in ``scenarios/``."""
    plant: str
    samples: int
    """Base sample in ``make report``."""
    claims: tuple[ComparativeClaim, ...]
    headline: ComparativeClaim


STUDIES = (
    StudyClaims(STUDY_FILE, "1-DOF, section 4.2, constant force", REPORT_SAMPLES, CLAIMS, HEADLINE),
    StudyClaims(PUMA_STUDY_FILE, "PUMA 560, section 4.3, constant force", PUMA_REPORT_SAMPLES, PUMA_CLAIMS, PUMA_HEADLINE),
)


def uncertainty_section(rep, reduced: bool, jobs: int) -> None:
    """Run the paper-choices studies (reduced size) and add the section and its figure to ``rep``."""
    rep.text(
        "## Claims under uncertainty\n\n"
        "The paper's comparative claims over samples of what it does not state: the studies "
        + " and ".join(f"`scenarios/{sc.file}`" for sc in STUDIES)
        + " (Saltelli designs, every strategy on the same samples and seeds). For each claim: the fraction of the "
        "design's independent samples (its A and B rows) in which it holds (95 % Wilson interval), and the varied "
        "key with the largest total Sobol index (ST, with its bootstrap 95 % half-width) of the claim's 0/1 outcome "
        "(what decides whether it holds) and of its deciding metric's ranks. `make report` runs reduced base "
        "samples, so the indices carry wide intervals (an ST above 1 is noise; the ordering of the keys is what "
        "they tell); the full studies narrow them. Where the top key's half-width is 0.1 or more, or the "
        "runner-up's interval reaches its, the table says the ordering is undecided. Every overshoot claim is "
        "checked under both readings of the overshoot, side by side (`docs/conventions.md`): the peak over f_d "
        "(`overshoot_pct`, the paper's) and the peak over the force the run settles to at the contact stage's "
        "end (`overshoot_settled_pct`); each claim that fails at the defaults gets its counterfactual. The "
        "start condition (`plant.start_offset_m`, `plant.approach`, `plant.approach_speed_m_s`) is among the "
        "varied keys."
        + (" **Reduced report**: a few samples of short runs, a smoke test; these fractions are not the "
           "studies'." if reduced else "")
        + "\n"
    )
    fractions = []
    for sc in STUDIES:
        fractions += _study_block(rep, sc, reduced, jobs)
    n = sorted({f[4] for f in fractions})
    rep.figure(_figure(fractions), "fig_claims_uncertainty.png",
               "Fraction of the paper-choices samples in which each comparative claim holds (95 % Wilson; "
               f"{' / '.join(str(k) for k in n)} independent samples)")  # fmt: skip


def _study_block(rep, sc: StudyClaims, reduced: bool, jobs: int) -> list[tuple]:
    samples = REDUCED_SAMPLES if reduced else sc.samples
    overrides = {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5} if reduced else None
    path = scenarios_dir() / sc.file
    study = load_study(path, samples=samples, overrides=overrides)
    full = load_study(path)
    out = Path(rep.out_dir) / f"study-{study.name}"
    out.mkdir(parents=True, exist_ok=True)
    plan, table = study_stage(rep, study, out, jobs)
    summary = write_summary(out, plan, table)
    rows = table.to_pylist()
    names = list(plan.strategies)
    metrics = tuple(sorted({c.metric for c in (*sc.claims, sc.headline)} | set(READINGS)))
    costs = sample_costs(rows, names, metrics)
    base = independent_rows(study.params.sampler, len(costs), len(study.vary))
    n = len(base)
    values = [plan.samples[i].values for i in base]
    full_runs = full.params.samples * (len(full.vary) + 2) * len(names)
    defaults = sample_costs(
        [run_row(Row(0, name, spec, study.scenario)) for name, spec in zip(plan.strategies, plan.specs)], names, metrics
    )[0]  # the base scenario's runs: the defaults a failing claim's counterfactual moves from
    independent = [costs[i] for i in base]

    lines = [
        f"### {sc.plant}: `scenarios/{sc.file}`\n",
        f"Base sample {samples}, {len(study.vary)} varied keys, {len(costs)} samples, {n} of them independent. "
        f"Full study: `fuzzy-foaic study {study.name}` (base sample {full.params.samples}, {full_runs} runs). "
        f"This study's summary (every statistic, P(first), win rates, profiles, Sobol bar charts): "
        f"[`{out.name}/summary.md`]({out.name}/summary.md). Varied: "
        + ", ".join(f"`{d.key}`" for d in study.vary)
        + ".\n",
        "An overshoot claim is checked under both readings, side by side: the peak over f_d (`overshoot_pct`, the "
        "paper's) and the peak over the force the run settles to at the contact stage's end "
        "(`overshoot_settled_pct`). \"at defaults\": on the base scenario's runs.\n",
        "| section | claim | holds in (peak over f_d) | 95 % Wilson | holds in (peak over settled) | 95 % Wilson "
        "| at defaults | decides the outcome (ST) | decides the metric (ST) | rule |",
        "|---|---|---:|---|---:|---|---|---|---|---|",
    ]
    fractions = []
    failing = []
    headline_idx = None
    for claim in (*sc.claims, sc.headline):
        by = outcomes_by_reading(claim, costs)
        every = by["overshoot_pct"]
        held = every[base]
        lo, hi = wilson_interval(float(held.sum()), n)
        fractions.append((claim, float(held.mean()), lo, hi, n))
        outcome_idx = sobol_indices(study.keys, every.tolist(), seed=study.params.seed)
        if claim is sc.headline:
            headline_idx = outcome_idx
        metric_idx = (summary.get("sobol") or {}).get(claim.metric, {}).get(claim.strategy)
        if outcome_idx:
            decides = _top_key(outcome_idx)
        else:
            decides = "n/a (never holds)" if every.sum() == 0 else ("n/a (always holds)" if every.all() else "n/a")
        settled = by.get("overshoot_settled_pct")
        second = fraction_cells(settled[base]) if settled is not None else ("-", "(not an overshoot claim)")
        at = holds_at_defaults(claim, defaults)
        at_cell = " / ".join("holds" if at[r] else "fails" for r in READINGS if r in at)
        failing += [(claim, r, by[r][base]) for r in at if not at[r]]
        lines.append(
            f"| {claim.ref} | {claim.text} | {held.mean():.0%} | [{lo:.0%}, {hi:.0%}] | {second[0]} | {second[1]} "
            f"| {at_cell} | {decides} | {claim.metric} of {claim.strategy}: {_top_key(metric_idx)} | {claim.rule} |"
        )
    lines.append("")
    lines.append(
        "**Counterfactuals** (each claim that fails at the defaults, under each reading: the smallest change of the "
        "paper's open choices, one key moved away from its default's reading, else two, under which it holds in at "
        "least half of the samples):\n"
    )
    lines += [counterfactual_line(c, r, counterfactual(study, values, h)) for c, r, h in failing] or ["- none fails."]
    lines.append("")
    headline = outcomes_by_reading(sc.headline, costs)
    fr, lo, hi = fractions[-1][1:4]
    sfr, slo, shi = _fraction(headline["overshoot_settled_pct"][base])
    lines.append(
        f"**Does Fuzzy-FO-AIC suppress the contact overshoot best ({sc.plant.split(',')[0]})?** It has the smallest "
        f"peak over f_d of the six in {fr:.0%} of the samples (95 % Wilson interval {lo:.0%}-{hi:.0%}), and the "
        f"smallest peak over its settled force in {sfr:.0%} ({slo:.0%}-{shi:.0%}). By reading "
        "of the paper (the hold fraction within each value, or half of the range, of each varied key; both readings):\n"
    )
    headline = headline["overshoot_pct"][base]
    table_rows = readings(study, values, headline)
    settled_rows = readings(study, values, outcomes_by_reading(sc.headline, costs)["overshoot_settled_pct"][base])
    lines.append(
        "| varied key | reading | holds in (peak over f_d) | 95 % Wilson | holds in (peak over settled) | 95 % Wilson "
        "| samples |\n|---|---|---:|---|---:|---|---:|"
    )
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
    ranked = sorted((r for r in table_rows if not math.isnan(r[2])), key=lambda r: -r[2])
    first = summary["ranking"][sc.headline.metric]["first"]
    order = sorted(names, key=lambda s: -first[s]["p"])
    winners = ", ".join(f"{s} {first[s]['p']:.0%}" for s in order if first[s]["p"] > 0)
    lines.append("")
    if not headline.any():
        lines.append(
            f"On the peak over f_d it holds in none of the {n} samples, under every reading of the open choices. "
            f"The smallest {sc.headline.metric} of the six "
            f"belongs to (P(first), ties shared): {winners}.\n"
        )
    else:
        best = ", ".join(f"`{k}` {lab}: {frac:.0%} [{wlo:.0%}, {whi:.0%}]" for k, lab, frac, (wlo, whi), _ in ranked[:3])
        never = [f"`{k}` {lab} ({frac:.0%})" for k, lab, frac, (_, whi), _ in ranked if whi < 0.1]
        pair = best_pair(study, values, headline)
        lines.append(
            f"Readings under which it holds most often, one key at a time: {best}. "
            + (f"Both `{pair[0]}` {pair[1]} and `{pair[2]}` {pair[3]}: it holds in {pair[4]:.0%} of those {pair[6]} "
               f"samples [{pair[5][0]:.0%}, {pair[5][1]:.0%}]. " if pair else "")
            + "It (almost) never holds (Wilson upper bound below 10 %) with "
            + (", ".join(never) if never else "no single reading")
            + ". "
            + _decider_sentence(headline_idx)
            + f" The smallest {sc.headline.metric} of the six belongs to (P(first), ties shared): {winners}.\n"
        )
    settled_first = summary["ranking"].get("overshoot_settled_pct", {}).get("first")
    if settled_first:
        lines.append(
            "The smallest peak over the settled force belongs to (P(first), ties shared): "
            + ", ".join(f"{s} {settled_first[s]['p']:.0%}" for s in sorted(names, key=lambda s: -settled_first[s]["p"])
                        if settled_first[s]["p"] > 0)
            + ".\n"
        )  # fmt: skip
    lines.append(steady_state_lead(study, values, independent))
    failures = summary["failures"]
    lines.append(
        "Failed runs (unstable, no contact, or contact lost in tracking) rank last on every metric: "
        + ", ".join(f"{s} {failures[s]['failed']}/{failures[s]['n']}" for s in names)
        + ".\n"
    )
    rep.text("\n".join(lines))
    return fractions


def _figure(fractions):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 0.45 * len(fractions) + 1.2))
    y = np.arange(len(fractions))[::-1]
    vals = [f for _, f, *_ in fractions]
    err = np.array([[f - lo, hi - f] for _, f, lo, hi, _ in fractions]).T
    colors = ["tab:green" if c.ref == "headline" else ("tab:orange" if c.ref.startswith("4.3") else "tab:blue") for c, *_ in fractions]
    ax.barh(y, vals, xerr=err, capsize=3, color=colors)
    ax.set_yticks(y, [c.text if len(c.text) < 60 else c.text[:57] + "..." for c, *_ in fractions], fontsize=7)
    ax.set_xlim(0, 1)
    ax.axvline(0.5, color="k", lw=0.5, ls=":")
    ax.set_xlabel("fraction of the independent samples in which the claim holds (blue: 1-DOF, orange: PUMA 560)")
    ax.grid(alpha=0.3, axis="x")
    return fig
