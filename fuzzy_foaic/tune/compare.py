"""Default against tuned on the held-out test set: paired statistics, rankings, ``comparison.md``
and the figures.

Every strategy runs every test scenario twice: with the scenario's own parameters (the default)
and with its tuned values applied. The comparison is paired, scenario by scenario, and uses the
study's statistics (:mod:`fuzzy_foaic.study.stats`): median, interquartile mean with a 95 %
bootstrap interval, failure rates with Wilson intervals, the rate at which tuned beats default
(ties count half, a missing value is the worst) and the median paired difference with a bootstrap
interval. A test run's objective is the tuning objective on that run alone (the penalty when it
fails). The ranking orders the strategies by their mean test objective, before and after tuning,
with the probability that each is best on a test scenario.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..bench.results import format_value, write_atomic
from ..study.plan import Row
from ..study.stats import aggregate, as_costs, bootstrap_ci, failure_rate, probability_first, win_rates
from ..study.summary import save_figure
from .objective import PENALTY, Objective
from .sets import Case, Target
from .tuner import Executor

COMPARE_METRICS = ("objective", "rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_pct")


def _median_axis(x, axis=-1):
    return np.median(x, axis=axis)


def evaluate_test(targets: list[Target], doc: dict, test: list[Case], objective: Objective, executor: Executor) -> dict:
    """Run the test set with the default and the tuned parameters; return per strategy and
    scenario the records, and the statistics."""
    rows: list[Row] = []
    index: dict[tuple[str, str, str], int] = {}
    for t in targets:
        best = doc["strategies"][t.name]["best"]
        for case in test:
            for which, sc in (("default", case.scenario), ("tuned", t.apply(case.scenario, best["params"]))):
                index[(t.name, case.label, which)] = len(rows)
                rows.append(Row(len(rows), t.name, t.spec, sc))
    records = executor.run(rows)
    runs: dict = {}
    for (name, label, which), i in index.items():
        rec = dict(records[i])
        rec.pop("sample", None)
        rec.pop("strategy", None)
        rec["objective"] = objective.of_runs([rec])[0]
        runs.setdefault(name, {}).setdefault(label, {})[which] = rec
    return {"scenarios": [c.label for c in test], "runs": runs, "stats": statistics(targets, test, runs)}


def statistics(targets: list[Target], test: list[Case], runs: dict) -> dict:
    labels = [c.label for c in test]
    names = [t.name for t in targets]
    per: dict = {}
    for j, name in enumerate(names):
        r = runs[name]
        entry: dict = {
            "failures": {w: failure_rate([r[s][w]["failed"] for s in labels]) for w in ("default", "tuned")},
            "metrics": {},
        }
        for mi, m in enumerate(COMPARE_METRICS):
            d = [r[s]["default"][m] for s in labels]
            u = [r[s]["tuned"][m] for s in labels]
            seed = 1000 * j + 10 * mi
            wins = win_rates(as_costs([[a, b] for a, b in zip(u, d)]))[0][1]
            diffs = [a - b for a, b in zip(u, d) if a is not None and b is not None]
            lo, hi = bootstrap_ci(diffs, statistic=_median_axis, seed=seed + 2) if diffs else (math.nan, math.nan)
            entry["metrics"][m] = {
                "default": aggregate(d, seed=seed),
                "tuned": aggregate(u, seed=seed + 1),
                "tuned_beats_default": wins,
                "median_difference": float(np.median(diffs)) if diffs else None,
                "median_difference_ci": [None if math.isnan(lo) else lo, None if math.isnan(hi) else hi],
                "pairs": len(diffs),
            }
        per[name] = entry
    ranking = {}
    for which in ("default", "tuned"):
        costs = as_costs([[runs[n][s][which]["objective"] for n in names] for s in labels])
        means = costs.mean(axis=0)
        order = sorted(range(len(names)), key=lambda k: (means[k], k))
        first = probability_first(costs)
        ranking[which] = {
            names[k]: {"mean_objective": float(means[k]), "rank": order.index(k) + 1, "first": first[k]}
            for k in range(len(names))
        }
    return {"strategies": per, "ranking": ranking}


# ----------------------------------------------------------------------------- markdown


def _c(v, digits: int = 3) -> str:
    return format_value(v, digits)


def _ci(pair, digits: int = 3) -> str:
    lo, hi = pair
    if lo is None or hi is None:
        return "-"
    return f"[{lo:.{digits}g}, {hi:.{digits}g}]"


def _obj(v) -> str:
    return "penalty" if v is not None and v >= PENALTY else _c(v)


FIGURES = ("convergence.png", "test_paired.png")
"""The figures :func:`write_figures` writes (in the tuning folder)."""


def _count(n: int, noun: str) -> str:
    """``1 training scenario``, ``3 training scenarios``."""
    return f"{n} {noun}" + ("" if n == 1 else "s")


def startup_warning(budget: int, startup_trials: int) -> str | None:
    """Why TPE never runs with this ``budget`` (every trial one of its random start-up trials), or ``None``."""
    if budget > startup_trials:
        return None
    return (
        f"--budget {budget} is not above --startup-trials {startup_trials}: every trial is a random start-up "
        "trial and TPE never runs (give a budget above it, or fewer start-up trials)"
    )


def markdown(doc: dict, test_doc: dict, figures: list[str]) -> str:
    """``comparison.md``."""
    st = doc["settings"]
    names = list(doc["strategies"])
    stats = test_doc["stats"]
    lines = ["# Equal-budget tuning: default against tuned on held-out scenarios\n"]
    lines.append(
        f"Every strategy got exactly {st['budget']} trials of {st['sampler']['name']} (Optuna {st['optuna']}, "
        f"seed {st['seed']}, {st['sampler']['n_startup_trials']} random start-up trials, batches of "
        f"{st['batch_size']}), trial 0 being its default parameters. Objective (lower is better): "
        f"`{st['objective']}` over the metrics averaged over the {_count(len(st['train']), 'training scenario')}; "
        f"a trial with a failed run (unstable, no contact, or contact lost) scores the penalty {PENALTY:g}.\n"
    )
    warning = startup_warning(st["budget"], st["sampler"]["n_startup_trials"])
    if warning:
        lines.append(f"**Warning:** {warning}.\n")
    lines.append("Training set: " + ", ".join(f"`{c['label']}`" for c in st["train"]) + ".  ")
    lines.append("Test set (none of it used for tuning): " + ", ".join(f"`{s}`" for s in test_doc["scenarios"]) + ".\n")
    lines.append("## Training objective\n")
    lines.append("| strategy | trials | default (trial 0) | best | best trial | failed trials | tuned values (default) |")
    lines.append("|---|---:|---:|---:|---:|---:|---|")
    for n in names:
        s = doc["strategies"][n]
        trials = s["trials"]
        default = next((t["objective"] for t in trials if t["number"] == 0), None)
        failed = sum(1 for t in trials if t["objective"] >= PENALTY)
        best = s["best"]
        vals = ", ".join(f"`{k}` = {v:.4g} ({s['defaults'][k]:.4g})" for k, v in best["params"].items())
        lines.append(
            f"| {n} | {len(trials)} | {_obj(default)} | {_obj(best['objective'])} | {best['number']} | {failed} | {vals} |"
        )
    if any(not doc["strategies"][n]["defaults_agree"] for n in names):
        lines.append("\nThe training scenarios do not all share the same defaults: trial 0 uses those of the first.")
    lines.append("\n## Ranking on the test set, before and after tuning\n")
    lines.append("Mean test objective (penalties included), its rank, and P(best on a test scenario) with its 95 % "
                 "Wilson interval.\n")
    lines.append("| strategy | default: mean | rank | P(best) | tuned: mean | rank | P(best) |")
    lines.append("|---|---:|---:|---|---:|---:|---|")
    rk = stats["ranking"]
    for n in sorted(names, key=lambda n: rk["tuned"][n]["rank"]):
        d, t = rk["default"][n], rk["tuned"][n]
        lines.append(
            f"| {n} | {_obj(d['mean_objective'])} | {d['rank']} | {d['first']['p']:.2f} {_ci(d['first']['ci'], 2)} "
            f"| {_obj(t['mean_objective'])} | {t['rank']} | {t['first']['p']:.2f} {_ci(t['first']['ci'], 2)} |"
        )
    lines.append("\n## Default against tuned, paired on the test set\n")
    lines.append(
        "Median and interquartile mean (95 % bootstrap interval) of each metric over the test scenarios; "
        "`tuned beats default`: fraction of scenarios where the tuned value is lower (ties half, a missing "
        "value the worst), 95 % Wilson; `median diff`: median of tuned - default over the scenarios where "
        "both exist, 95 % bootstrap interval. A small test set gives wide intervals.\n"
    )
    for n in names:
        e = stats["strategies"][n]
        fd, ft = e["failures"]["default"], e["failures"]["tuned"]
        lines.append(f"### {n}\n")
        lines.append(f"Failed runs: default {fd['failed']}/{fd['n']}, tuned {ft['failed']}/{ft['n']}.\n")
        lines.append("| metric | default median | default IQM [95 %] | tuned median | tuned IQM [95 %] "
                     "| tuned beats default | median diff [95 %] |")
        lines.append("|---|---:|---|---:|---|---|---|")
        for m, v in e["metrics"].items():
            d, t, w = v["default"], v["tuned"], v["tuned_beats_default"]
            lines.append(
                f"| {m} | {_c(d['median'])} | {_c(d['iqm'])} {_ci(d['iqm_ci'])} | {_c(t['median'])} "
                f"| {_c(t['iqm'])} {_ci(t['iqm_ci'])} | {w['rate']:.2f} {_ci(w['ci'], 2)} "
                f"| {_c(v['median_difference'])} {_ci(v['median_difference_ci'])} |"
            )
        lines.append("")
    lines.append("## Test objective per scenario (default / tuned)\n")
    lines.append("| scenario | " + " | ".join(names) + " |")
    lines.append("|---|" + "---:|" * len(names))
    for s in test_doc["scenarios"]:
        cells = [f"{_obj(test_doc['runs'][n][s]['default']['objective'])} / "
                 f"{_obj(test_doc['runs'][n][s]['tuned']['objective'])}" for n in names]
        lines.append(f"| `{s}` | " + " | ".join(cells) + " |")
    lines.append("")
    for f in figures:
        lines.append(f"![{f}]({f})\n")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- figures


def write_figures(out_dir: Path, doc: dict, test_doc: dict) -> list[str]:
    """``convergence.png`` (best training objective against trial) and ``test_paired.png``
    (each test scenario's objective, default against tuned); returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(doc["strategies"])
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for n in names:
        trials = doc["strategies"][n]["trials"]
        x = [t["number"] for t in trials]
        y = [t["objective"] for t in trials]
        ok = [(a, b) for a, b in zip(x, y) if b < PENALTY]
        line = ax.step(x, np.minimum.accumulate(y), where="post", label=n)[0]
        if ok:
            ax.plot(*zip(*ok), ".", color=line.get_color(), alpha=0.35, ms=4)
    ax.set_xlabel("trial")
    ax.set_ylabel("training objective (best so far; dots: each trial)")
    finite = [t["objective"] for n in names for t in doc["strategies"][n]["trials"] if t["objective"] < PENALTY]
    if finite and min(finite) > 0 and max(finite) / min(finite) > 20:
        ax.set_yscale("log")
    if finite:
        ax.set_ylim(top=max(finite) * 1.1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"convergence: {doc['settings']['objective']}", fontsize=9)
    save_figure(fig, out_dir / "convergence.png")

    fig, axes = plt.subplots(1, len(names), figsize=(2.4 * len(names) + 1.0, 3.6), sharey=True, squeeze=False)
    runs = test_doc["runs"]
    cap = max([v for n in names for s in runs[n] for v in (runs[n][s]["default"]["objective"],
                                                          runs[n][s]["tuned"]["objective"]) if v < PENALTY] or [1.0])
    for ax, n in zip(axes[0], names):
        for s in test_doc["scenarios"]:
            a, b = runs[n][s]["default"]["objective"], runs[n][s]["tuned"]["objective"]
            ya, yb = min(a, 1.5 * cap), min(b, 1.5 * cap)
            ax.plot([0, 1], [ya, yb], "o-", alpha=0.6, ms=3)
        ax.axhline(1.5 * cap, color="0.5", lw=0.8, ls=":")
        ax.set_xticks([0, 1], ["default", "tuned"])
        ax.set_xlim(-0.3, 1.3)
        ax.set_title(n, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("test objective per scenario (dotted: failed)")
    save_figure(fig, out_dir / "test_paired.png")
    return list(FIGURES)


def write_comparison(out_dir: Path, doc: dict, test_doc: dict) -> Path:
    figures = write_figures(out_dir, doc, test_doc)
    path = out_dir / "comparison.md"
    write_atomic(path, markdown(doc, test_doc, figures))
    return path
