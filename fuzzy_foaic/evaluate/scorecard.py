"""The scorecard's numbers: per strategy and metric the study's aggregates (the interquartile mean
with its seeded bootstrap interval), the probability of being better than each built-in (paired
over the common test samples), failure rates with Wilson intervals, performance profiles, the
tuned parameters, and one plain sentence per metric.

Every statistic comes from :mod:`fuzzy_foaic.study.stats`; the aggregates and failure rates are
those :func:`fuzzy_foaic.study.summary.summarize` gave for the strategy's study, unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.registry import builtin_names
from ..study.sampler import independent_rows
from ..study.stats import aggregate, as_costs, failure_rate, performance_profile, ranked_value, win_rates

FORMAT = "fuzzy_foaic.scorecard/2"
"""2: ``strategy_source``, ``ranks`` (ties share a rank; none on a metric without values)."""
PROFILE_POINTS = 41
"""Thresholds ``tau`` of a performance profile (evenly spaced from 0 to the largest finite value)."""


def order(results: dict[str, dict]) -> list[str]:
    """The strategies: the evaluated ones (as given), then the built-ins in the paper's order."""
    builtins = [b for b in builtin_names() if b in results]
    return [n for n in results if n not in builtins] + builtins


def _by_sample(result: dict) -> dict[int, dict]:
    test = result["test"]
    idx = set(independent_rows(test["sampler"], test["samples"], len(test["varied"])))
    return {r["sample"]: r for r in test["records"] if r["sample"] in idx}


def better_than(a: dict, b: dict, metric: str) -> dict:
    """P(``a`` better than ``b`` on ``metric``) over the test samples both have (a failed run or a
    missing value is the worst; ties half), with its 95 % Wilson interval (:func:`win_rates`)."""
    ra, rb = _by_sample(a), _by_sample(b)
    common = sorted(set(ra) & set(rb))
    if not common:
        return {"rate": None, "ci": [None, None], "pairs": 0}
    costs = as_costs([[ranked_value(ra[i], metric), ranked_value(rb[i], metric)] for i in common])
    w = win_rates(costs)[0][1]
    return {"rate": w["rate"], "ci": list(w["ci"]), "pairs": len(common)}


def profiles(results: dict[str, dict], names: list[str], metric: str) -> dict:
    """Performance profiles of ``metric``: per strategy the fraction of test samples with a value
    ``<= tau`` (a failed run never counts), over :data:`PROFILE_POINTS` thresholds."""
    values = {n: [ranked_value(r, metric) for r in _by_sample(results[n]).values()] for n in names}
    finite = [v for vs in values.values() for v in vs if v is not None and math.isfinite(v)]
    top = max(finite) if finite else 1.0
    taus = np.linspace(0.0, top if top > 0 else 1.0, PROFILE_POINTS)
    return {"taus": [float(t) for t in taus],
            "fraction": {n: [float(x) for x in performance_profile(values[n], taus)] for n in names}}


def all_failed(failures: dict) -> bool:
    """Every test run failed (or there was none): such a strategy ranks last on every metric."""
    return not failures["n"] or failures["failed"] == failures["n"]


def ranks(values: dict[str, tuple[bool, float | None]]) -> dict[str, int | None]:
    """Competition ranks (``1224``) of ``{name: (all_failed, iqm)}``, lower IQM first, a strategy
    whose runs all failed after every other and a missing IQM after every value; ``None`` for
    every strategy when no strategy has a value (a metric without values ranks nobody). Ties
    share a rank, so the ranks do not depend on the order of the strategies."""
    if all(v is None for _, v in values.values()):
        return {n: None for n in values}
    key = {n: (1.0 if failed else 0.0, 0.0 if failed else math.inf if v is None else v)
           for n, (failed, v) in values.items()}
    return {n: 1 + sum(key[o] < key[n] for o in values) for n in values}


def _ranks(results: dict, names: list[str], metric: str) -> dict[str, int | None]:
    return ranks({n: (all_failed(results[n]["test"]["failures"]), results[n]["test"]["metrics"][metric]["iqm"])
                  for n in names})


def _ranking(rank: dict[str, int | None]) -> list[str]:
    """The names by rank (ties by name); empty when nobody has a rank."""
    return sorted((n for n, r in rank.items() if r is not None), key=lambda n: (rank[n], n))


def num(v, digits: int = 3, missing: str = "n/a") -> str:
    """``v`` to ``digits`` significant digits, without an exponent from 1e-4 to 1e6 (``1230``,
    not ``1.23e+03``; ``100``, not ``1e+02``): the one number format of the scorecard."""
    if v is None:
        return missing
    short = float(f"{v:.{digits}g}")
    return f"{short:.{digits}g}" if short and not 1e-4 <= abs(short) < 1e6 else f"{short:g}"


def pct(v) -> str:
    """A fraction as a whole percent (``25 %``); ``n/a`` without one. The one format of every
    rate of the scorecard (failure rates, probabilities of improvement, in tables and sentences)."""
    return "n/a" if v is None else f"{100 * v:.0f} %"


def pct_ci(v, ci) -> str:
    """``25 % [12 %, 44 %]``: a rate with its 95 % interval, in :func:`pct`'s format."""
    lo, hi = ci
    return pct(v) if lo is None or hi is None else f"{pct(v)} [{pct(lo)}, {pct(hi)}]"


def sentence(name: str, metric: str, card: dict) -> str:
    """Where ``name`` stands on ``metric``, with its interval, in one sentence."""
    s = card["strategies"][name]
    agg = s["metrics"][metric]
    ranking = card["ranking"][metric]
    head = f"On {metric} (lower is better) {name}"
    if not ranking:
        return f"{head}: no values (no strategy has a value on any test sample), so no rank."
    rank = card["ranks"][metric][name]
    tied = sum(r == rank for r in card["ranks"][metric].values()) > 1
    where = f"rank {rank} of {len(ranking)}{' (tied)' if tied else ''}"
    if all_failed(s["failures"]):
        text = f"{head}: every test run failed (a failed run is the worst value), {where}"
    elif not agg["n"]:
        text = f"{head} has no value on any test sample (its runs failed or never reached it), {where}"
    else:
        lo, hi = agg["iqm_ci"]
        interval = f"95 % interval {num(lo)} to {num(hi)}" if lo is not None else "too few values for an interval"
        samples = f"{agg['n']} test sample{'s' if agg['n'] != 1 else ''}"
        text = f"{head} has an interquartile mean of {num(agg['iqm'])} ({interval}, {samples}), {where}"
    others = [b for b in ranking if b in s["better_than"]]
    if others:
        best = others[0]
        p = s["better_than"][best][metric]
        text += (f"; it beats the best other built-in there, {best}, on {pct(p['rate'])} of the paired samples "
                 f"(95 % interval {pct(p['ci'][0])} to {pct(p['ci'][1])})")
    return text + "."


def pooled(tests: dict[str, dict], metrics) -> dict:
    """The parts' test results as one test set: every independent sample of every part (renumbered
    after the parts before it; ``part`` names its part), the IQM and bootstrap interval of each
    metric over all of them (seeded with the first part's seed) and the failure rate."""
    records, offset = [], 0
    for part, test in tests.items():
        idx = set(independent_rows(test["sampler"], test["samples"], len(test["varied"])))
        records += [{**r, "sample": offset + r["sample"], "part": part} for r in test["records"] if r["sample"] in idx]
        offset += test["samples"]
    seed = next(iter(tests.values()))["seed"]
    return {
        "study": "pooled: " + ", ".join(tests),
        "samples": offset,
        "independent_samples": len(records),
        "sampler": "pooled",
        "seed": seed,
        "varied": [],
        "failures": failure_rate([r["failed"] for r in records]),
        "metrics": {m: aggregate([r[m] for r in records], seed=seed + 1000 * i) for i, m in enumerate(metrics)},
        "records": records,
    }


def _section(results: dict[str, dict], names: list[str], metrics: list[str]) -> dict:
    """Ranks, per-strategy statistics (failures, metrics, P(better than each built-in)) and the
    sentences of one test set (``results[n]["test"]``)."""
    builtins = [n for n in names if results[n]["builtin"]]
    sec: dict = {"ranks": {m: _ranks(results, names, m) for m in metrics}, "strategies": {}}
    sec["ranking"] = {m: _ranking(sec["ranks"][m]) for m in metrics}
    for n in names:
        r = results[n]
        sec["strategies"][n] = {
            "failures": r["test"]["failures"],
            "metrics": r["test"]["metrics"],
            "better_than": {b: {m: better_than(r, results[b], m) for m in metrics} for b in builtins if b != n},
        }
    sec["sentences"] = {n: {m: sentence(n, m, sec) for m in metrics} for n in names}
    sec["profiles"] = {m: profiles(results, names, m) for m in metrics}
    return sec


def build(protocol_doc: dict, settings: dict, results: dict[str, dict], evaluated: list[str]) -> dict:
    """The content of ``scorecard.json`` (timings under ``timings`` only): the test set's section
    (pooled over the parts of a test set of several studies) and, per part, its own."""
    names = order(results)
    metrics = settings["score"]["metrics"]
    top = _section(results, names, metrics)
    card: dict = {
        "format": FORMAT,
        "protocol": protocol_doc,
        "settings": settings,
        "evaluated": list(evaluated),
        "strategies": {},
        "ranks": top["ranks"],
        "ranking": top["ranking"],
        "profiles": top["profiles"],
    }
    for n in names:
        r = results[n]
        tuning = r["tuning"]
        card["strategies"][n] = {
            "spec": r["spec"],
            "builtin": r["builtin"],
            "strategy_source": r.get("strategy_source"),
            "tuned": {"params": tuning["best"]["params"], "defaults": tuning["defaults"],
                      "trial": tuning["best"]["number"], "objective": tuning["best"]["objective"],
                      "default_objective": tuning["default_objective"], "trials": tuning["trials"]},
            **top["strategies"][n],
        }
    card["sentences"] = top["sentences"]
    parts = [p for p in results[names[0]].get("parts", {})] if names else []
    if parts:
        card["parts"] = {p: _section({n: {**results[n], "test": results[n]["parts"][p]} for n in names}, names, metrics)
                         for p in parts}
    card["timings"] = {n: results[n].get("timing_s") for n in names}
    return card
