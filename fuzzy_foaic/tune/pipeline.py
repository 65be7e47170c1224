"""The whole tuning: load the sets, tune every strategy, write the fragments, evaluate and compare
on the test set (``fuzzy-foaic tune`` and the report's equal-budget section)."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

from ..bench.construct import distinct_strategies
from ..bench.results import write_atomic
from .compare import evaluate_test, startup_warning, write_comparison
from .fragment import fragment_text
from .sets import load_set, make_target
from .tuner import RESULTS_NAME, Executor, Settings, progress_printer, tune


@dataclass
class Outcome:
    doc: dict
    """The content of ``tuning.json`` (with the test evaluation under ``test``)."""
    comparison: Path
    fragments: dict[str, Path]


def run_tuning(
    strategies: list[str],
    train: list[str],
    test: list[str],
    settings: Settings,
    out_dir: Path,
    executor: str = "local",
    jobs: int = 1,
    address: str | None = None,
    meta: dict | None = None,
    overrides: dict | None = None,
    engine: str = "batch",
    backend: str = "mujoco",
) -> Outcome:
    """Tune ``strategies`` on ``train`` with ``settings`` and compare on ``test``; every file in ``out_dir``.
    ``overrides`` (dotted key -> value, as ``--set``) apply to every scenario of both sets."""
    distinct_strategies(strategies)  # one name, one controller: before any set is loaded
    train_cases = load_set(train, "--train", strategies, overrides)
    test_cases = load_set(test, "--test", strategies, overrides)
    overlap = {c.label for c in train_cases} & {c.label for c in test_cases}
    if overlap:
        raise_overlap(sorted(overlap))
    targets = [make_target(s, train_cases) for s in strategies]
    warning = startup_warning(settings.budget, settings.startup_trials)

    def warn() -> None:  # once every check passed (a refused command prints its error alone)
        if warning:  # the inputs are valid: the tuning starts, to no use of TPE
            print(f"warning: {warning}", file=sys.stderr)

    if backend != "mujoco":
        meta = {**(meta or {}), "backend": backend}  # float32 physics: the tuning says which
    with Executor(executor, jobs, address, engine, backend) as ex:
        doc = tune(targets, train_cases, settings, out_dir, ex, progress_printer(settings.budget), meta, on_start=warn)
        test_doc = evaluate_test(targets, doc, test_cases, settings.objective, ex)
    doc["test"] = test_doc
    write_atomic(out_dir / RESULTS_NAME, json.dumps(doc, indent=2, allow_nan=False) + "\n")
    fragments = {}
    for t in targets:
        s = doc["strategies"][t.name]
        best = s["best"]
        default = next(tr["objective"] for tr in s["trials"] if tr["number"] == 0)
        header = [
            f"Tuned parameters of {t.name} (fuzzy-foaic tune): trial {best['number']}, the best of "
            f"{s['trials_done']} ({settings.objective.text} = {best['objective']:.6g} on the training set; "
            f"default, trial 0: {default:.6g}).",
            f"Apply with: fuzzy-foaic bench SCENARIO --params {out_dir / (t.name + '.toml')}",
        ]
        path = out_dir / f"{t.name}.toml"
        write_atomic(path, fragment_text(t.name, best["params"], header))
        fragments[t.name] = path
    comparison = write_comparison(out_dir, doc, test_doc)
    return Outcome(doc, comparison, fragments)


def raise_overlap(labels: list[str]) -> None:
    from ..scenario import ScenarioError

    raise ScenarioError(f"--test: {', '.join(labels)} also in --train; the test set must be held out")
