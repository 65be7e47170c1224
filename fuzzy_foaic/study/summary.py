"""A study's summary: ``summary.json``, ``summary.md`` and PNG figures, from its table.

Per strategy and metric: the aggregates of :func:`.stats.aggregate`; per strategy: the failure
rate; per ranking metric: the probability of ranking first, the pairwise win rates and the
performance profiles; with ``sampler = "saltelli"``: Sobol indices per varied key.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from ..bench.results import format_value, save_figure_atomic, write_atomic
from .columns import RESULT_METRICS
from .plan import Plan
from .sampler import independent_rows, unit_samples
from .sensitivity import morris_indices, sobol_indices
from .stats import (
    aggregate,
    as_costs,
    failure_rate,
    performance_profile,
    probability_first,
    ranked_value,
    win_rates,
)

RANK_METRICS = ("overshoot_pct", "overshoot_settled_pct", "settling_time_s", "rms_error_pct", "max_error_pct")
"""The metrics that rank the strategies (lower is better; a missing value is the worst)."""


def summarize(plan: Plan, table) -> dict:
    """Every statistic of the study's (complete) table, as plain JSON values."""
    study = plan.study
    rows = table.to_pylist()
    names = list(plan.strategies)
    n = len(plan.samples)
    by = {(r["sample"], r["strategy"]): r for r in rows}
    missing = n * len(names) - len(by)
    if missing:
        raise ValueError(f"the study table lacks {missing} rows: summarize a complete study")
    seed = study.params.seed
    idx = independent_rows(study.params.sampler, n, len(study.vary))
    out: dict = {
        "study": study.name,
        "source": study.source,
        "scenario": study.scenario.name,
        "samples": n,
        "independent_samples": len(idx),
        "base_samples": study.params.samples,
        "sampler": study.params.sampler,
        "seed": seed,
        "strategies": names,
        "varied": [{"key": d.key, "distribution": d.describe()} for d in study.vary],
        "failures": {},
        "metrics": {},
        "ranking": {},
        "sobol": None,
        "morris": None,
    }
    for s in names:
        out["failures"][s] = failure_rate([by[(i, s)]["failed"] for i in idx])
    for mi, m in enumerate(RESULT_METRICS):
        out["metrics"][m] = {
            s: aggregate([by[(i, s)][m] for i in idx], seed=seed + 1000 * mi + j) for j, s in enumerate(names)
        }
    for m in RANK_METRICS:
        costs = as_costs([[ranked_value(by[(i, s)], m) for s in names] for i in idx])
        first = probability_first(costs)
        wins = win_rates(costs)
        out["ranking"][m] = {
            "first": {s: first[j] for j, s in enumerate(names)},
            "wins": {s: {t: wins[j][k] for k, t in enumerate(names) if k != j} for j, s in enumerate(names)},
        }
    if study.params.sampler == "saltelli":
        # Indices of the metrics' RANKS (a missing value ranks last): a few diverging runs with a
        # 10^4 % overshoot would otherwise own the variance. "failed" is 0/1 (its ranks are affine in it).
        out["sobol"] = {}
        for m in (*RANK_METRICS, "failed"):
            out["sobol"][m] = {}
            for s in names:
                y = _rank_input(by, s, m, n)
                out["sobol"][m][s] = sobol_indices(study.keys, rankdata(y).tolist(), seed=seed)
    if study.params.sampler == "morris":  # elementary effects of the ranks, as for Sobol
        x = unit_samples(study.params.samples, len(study.vary), "morris", seed)
        out["morris"] = {}
        for m in (*RANK_METRICS, "failed"):
            out["morris"][m] = {}
            for s in names:
                y = _rank_input(by, s, m, n)
                out["morris"][m][s] = morris_indices(study.keys, x, rankdata(y).tolist(), seed=seed)
    return out


def _rank_input(by: dict, strategy: str, metric: str, n: int) -> np.ndarray:
    """Strategy's ``metric`` over the ``n`` samples as the sensitivity indices take it: ``failed``
    itself as 0/1, any other metric with a failed run's value the worst (:func:`ranked_value`)."""
    rows = [by[(i, strategy)] for i in range(n)]
    values = [r[metric] if metric == "failed" else ranked_value(r, metric) for r in rows]
    return as_costs([[v] for v in values])[:, 0]


def _cell(v, digits: int = 3) -> str:
    return format_value(v, digits)


def _ci(pair, digits: int = 3, scale: float = 1.0) -> str:
    lo, hi = pair
    if lo is None or hi is None:
        return "-"
    return f"[{lo * scale:.{digits}g}, {hi * scale:.{digits}g}]"


def markdown(summary: dict, figures: list[str]) -> str:
    """The summary as Markdown tables."""
    names = summary["strategies"]
    lines = [f"# Study {summary['study']}\n"]
    lines.append(
        f"{summary['samples']} samples ({summary['sampler']}, seed {summary['seed']}) of the scenario "
        f"`{summary['scenario']}` x {len(names)} strategies, the same samples and seeds for every "
        "strategy (paired). Lower is better for every metric; a missing value (never settled) "
        "ranks last and is left out of the aggregates (`n` counts the values).\n"
    )
    if summary["independent_samples"] != summary["samples"]:
        lines.append(
            f"The statistics with intervals use the {summary['independent_samples']} independent base rows "
            "(A and B) of the Saltelli design; the Sobol indices use all of them.\n"
        )
    lines.append("| varied key | distribution |\n|---|---|")
    lines += [f"| `{v['key']}` | {v['distribution']} |" for v in summary["varied"]]
    lines.append("\n## Failures (unstable, no contact, or contact lost in tracking)\n")
    lines.append("| strategy | failed | rate | 95 % Wilson |\n|---|---:|---:|---|")
    for s in names:
        f = summary["failures"][s]
        lines.append(f"| {s} | {f['failed']}/{f['n']} | {_cell(f['rate'])} | {_ci(f['ci'])} |")
    lines.append("\n## Metrics (median, interquartile mean with 95 % bootstrap interval, 5th-95th percentiles)\n")
    for m, per in summary["metrics"].items():
        if not any(per[s]["n"] for s in names):
            continue  # no value on this plant (e.g. the arms' path metrics on the 1-DOF)
        rank = summary["ranking"].get(m)
        head = "| strategy | n | median | IQM | IQM 95 % CI | p05 | p95 |"
        sep = "|---|---:|---:|---:|---|---:|---:|"
        if rank:
            head += " P(first) | 95 % Wilson |"
            sep += "---:|---|"
        lines.append(f"### {m}\n\n{head}\n{sep}")
        for s in names:
            a = per[s]
            line = (
                f"| {s} | {a['n']} | {_cell(a['median'])} | {_cell(a['iqm'])} | {_ci(a['iqm_ci'])} "
                f"| {_cell(a['p05'])} | {_cell(a['p95'])} |"
            )
            if rank:
                fst = rank["first"][s]
                line += f" {fst['p']:.3f} | {_ci(fst['ci'])} |"
            lines.append(line)
        lines.append("")
    lines.append("## Pairwise win rates (row beats column: lower metric on the same sample; ties count half)\n")
    for m, rank in summary["ranking"].items():
        lines.append(f"### {m}\n\n| | " + " | ".join(names) + " |\n|---|" + "---:|" * len(names))
        for s in names:
            cells = []
            for t in names:
                w = rank["wins"][s].get(t)
                cells.append("-" if w is None else f"{w['rate']:.2f} {_ci(w['ci'], 2)}")
            lines.append(f"| {s} | " + " | ".join(cells) + " |")
        lines.append("")
    if summary.get("sobol"):
        lines.append(
            "## Sobol indices (first-order S1 / total ST, SALib; 95 % half-widths in the JSON)\n\n"
            "Of each metric's ranks over the samples (a missing value ranks last), so that a few diverging "
            "runs do not own the variance; of the 0/1 outcome for `failed`. With a small base sample the "
            "indices are noisy (an ST above 1 is noise); the ordering of the keys is what they tell.\n"
        )
        keys = [v["key"] for v in summary["varied"]]
        lines += _index_tables(summary["sobol"], names, keys, lambda i: f"{i['S1']:.2f} / {i['ST']:.2f}")
        lines.append("n/a: a run has no value for the metric (or it never varies), so the indices are undefined.\n")
    if summary.get("morris"):
        lines.append(
            "## Morris elementary effects (mu* / sigma of each metric's ranks, SALib)\n\n"
            "mu*: the mean absolute effect of moving the key by 2/3 of its range (in ranks of the samples); "
            "sigma: its spread (a non-linear or interacting key).\n"
        )
        keys = [v["key"] for v in summary["varied"]]
        lines += _index_tables(summary["morris"], names, keys, lambda i: f"{i['mu_star']:.3g} / {i['sigma']:.3g}")
    for f in figures:
        lines.append(f"![{f}]({f})\n")
    return "\n".join(lines) + "\n"


def write_summary(out_dir: Path, plan: Plan, table) -> dict:
    """Write ``summary.json``, the figures and ``summary.md`` (each atomically); return the summary,
    with ``"figures"``: the names of the figures written (not in ``summary.json``)."""
    summary = summarize(plan, table)
    write_atomic(out_dir / "summary.json", json.dumps(_finite(summary), indent=2, allow_nan=False) + "\n")
    figures = write_figures(out_dir, summary, table)
    write_atomic(out_dir / "summary.md", markdown(summary, figures))
    return {**summary, "figures": list(figures)}


def _finite(v):
    """The summary with every non-finite float (an undefined index or interval) as ``null``."""
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _index_tables(per_metric: dict, names: list[str], keys: list[str], cell) -> list[str]:
    """One Markdown table per metric: strategies as rows, varied keys as columns, ``cell(index)``
    of each key's sensitivity index (``n/a`` where a strategy's indices are undefined)."""
    lines = []
    for m, per in per_metric.items():
        lines.append(f"### {m}\n\n| strategy | " + " | ".join(f"`{k}`" for k in keys) + " |")
        lines.append("|---|" + "---:|" * len(keys))
        for s in names:
            idx = per[s]
            cells = ["n/a"] * len(keys) if idx is None else [cell(idx[k]) for k in keys]
            lines.append(f"| {s} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def save_figure(fig, path: Path) -> None:
    """Write a matplotlib figure as PNG atomically (a temporary file renamed over ``path``) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        save_figure_atomic(fig, path, dpi=100)
    finally:
        plt.close(fig)


def write_figures(out_dir: Path, summary: dict, table) -> list[str]:
    """``profiles.png`` (performance profiles), ``rank_first.png`` (P(first) and failure rate) and,
    with a Saltelli design, ``sobol.png`` (total indices); returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = summary["strategies"]
    rows = table.to_pylist()
    by = {(r["sample"], r["strategy"]): r for r in rows}
    n = summary["samples"]
    idx = independent_rows(summary["sampler"], n, len(summary["varied"]))
    written = []

    fig, axes = plt.subplots(1, len(RANK_METRICS), figsize=(4.0 * len(RANK_METRICS), 3.4))
    for ax, m in zip(axes, RANK_METRICS):
        vals = {s: [ranked_value(by[(i, s)], m) for i in idx] for s in names}  # a failed run never <= tau
        finite = [v for vs in vals.values() for v in vs if v is not None and math.isfinite(v)]
        # up to the pooled 95th percentile: a few diverging runs would squash the rest
        hi = float(np.percentile(finite, 95)) * 1.1 if finite else 1.0
        lo = min(finite) if finite else 0.0
        taus = np.linspace(lo, hi if hi > lo else lo + 1.0, 200)
        for s in names:
            ax.plot(taus, performance_profile(vals[s], taus), label=s)
        ax.set_xlabel(f"tau ({m}, to the pooled 95th percentile)")
        ax.set_ylabel("fraction of samples <= tau")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{summary['study']}: performance profiles ({len(idx)} samples)")
    save_figure(fig, out_dir / "profiles.png")
    written.append("profiles.png")

    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    groups = [*RANK_METRICS, "failure rate"]
    width = 0.8 / len(names)
    for j, s in enumerate(names):
        heights = [summary["ranking"][m]["first"][s]["p"] for m in RANK_METRICS] + [summary["failures"][s]["rate"]]
        cis = [summary["ranking"][m]["first"][s]["ci"] for m in RANK_METRICS] + [summary["failures"][s]["ci"]]
        err = np.array([[h - c[0], c[1] - h] for h, c in zip(heights, cis)]).T
        ax.bar(np.arange(len(groups)) + j * width, heights, width, yerr=err, capsize=2, label=s)
    ax.set_xticks(np.arange(len(groups)) + 0.4 - width / 2, [f"P(first)\n{m}" for m in RANK_METRICS] + ["failure\nrate"])
    ax.set_ylabel("probability (95 % Wilson)")
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3, axis="y")
    save_figure(fig, out_dir / "rank_first.png")
    written.append("rank_first.png")

    if summary.get("sobol"):
        keys = [v["key"] for v in summary["varied"]]
        metrics = list(summary["sobol"])
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 0.35 * len(keys) + 2.2), sharey=True)
        for ax, m in zip(np.atleast_1d(axes), metrics):
            height = 0.8 / len(names)
            for j, s in enumerate(names):
                idx = summary["sobol"][m][s]
                st = [idx[k]["ST"] if idx else 0.0 for k in keys]
                ax.barh(np.arange(len(keys)) + j * height, st, height, label=s)
            ax.set_title(f"total Sobol index: {m}", fontsize=9)
            ax.set_xlim(0, 1.05)
            ax.grid(alpha=0.3, axis="x")
        first = np.atleast_1d(axes)[0]
        first.set_yticks(np.arange(len(keys)) + 0.4 - height / 2, keys, fontsize=7)
        first.legend(fontsize=6)
        save_figure(fig, out_dir / "sobol.png")
        written.append("sobol.png")
    return written
