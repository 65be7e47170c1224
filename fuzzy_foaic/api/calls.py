"""The Python API's calls: one run, many runs, a study, a tuning and an evaluation, on the engines the command line uses.

Each takes what :mod:`.inputs` takes (a scenario as a shipped name, a path or a ``Scenario``; a
strategy as a name, ``"module:attr"``, a class or a factory; values as a mapping of dotted keys
and keywords) and returns a result object of :mod:`.results`. Output folders (``out``) are
created where missing; without one, a run keeps its results in memory and a study, tuning or
evaluation writes into a temporary folder removed afterwards.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..bench.batch import run_lockstep
from ..bench.loop import expand_runs
from ..bench.pool import worker_pool
from ..bench.records import RunSpec
from ..bench.results import environment_metadata, lock_output, write_results
from ..bench.runner import check_plan, lockstep_batches, record_of
from ..bench.runner import run_many as run_many_engine
from ..control.registry import builtin_names, provenance, resolve
from ..scenario import Scenario
from .inputs import (
    ApiError,
    as_int,
    as_path,
    as_scenario,
    as_study_path,
    check_main_guard,
    dotted_values,
    out_folder,
    python_words,
    strategy_spec,
    strategy_specs,
    with_values,
)
from .results import EvaluationResult, RunResult, RunSet, StudyResult, TuningResult


def load_scenario(name: Any, values: Mapping[str, Any] | None = None, **keywords: Any) -> Scenario:
    """The validated scenario ``name`` (a shipped name such as ``"puma560-sine"`` or
    ``"sweeps/onedof-alpha"``, a path, or a :class:`~fuzzy_foaic.scenario.Scenario`), with
    ``values`` (dotted keys, ``{"force.magnitude_n": 12.0}``) and ``keywords`` (``duration_s=2.0``,
    ``force__magnitude_n=12.0``) applied through :meth:`Scenario.with_values` (validated across
    tables, recorded in its ``overrides``)."""
    with python_words():
        return with_values(as_scenario(name), dotted_values(values, keywords))


def run(
    scenario: Any,
    strategy: Any = "fuzzy-fo-aic",
    values: Mapping[str, Any] | None = None,
    *,
    params: Mapping[str, Any] | None = None,
    seed: Any = None,
    out: Any = None,
    **keywords: Any,
) -> RunResult:
    """Run one strategy on one scenario; return its :class:`~fuzzy_foaic.api.RunResult`.

    Args:
        scenario: a shipped name (``"onedof-sine"``), a path (``str`` or ``os.PathLike``) or a
            ``Scenario``; not a sweep's file (its runs: :func:`run_many`).
        strategy: a name (``"io-aic"``), an installed plug-in's name, ``"module:attr"``, a class or a
            factory function ``(period_s, **params) -> strategy``.
        values: dotted scenario keys to change (``{"timing.duration_s": 2.0}``, a strategy's own
            ``{"strategy.<name>.<key>": v}``); validated as loading a file validates them.
        params: the strategy's own parameters (``{"kp": 1e-5}``: its ``[strategy.<name>]`` table,
            validated against its ``Params``; the built-ins' shared groups as ``"fractional.alpha"``).
        seed: the scenario's seed (``scenario.seed``: the sensor noise), a whole number in
            ``[0, 2**32 - 1]`` (NumPy integers too).
        out: a folder (created where missing) for ``results.json``, ``results.csv`` and ``table.md``.
        **keywords: scenario keys by field name (``duration_s=2.0``) or ``table__key=value``.

    Deterministic: the same arguments give the same traces and metrics."""
    with python_words():
        strategy = strategy_spec(strategy, "strategy")
        values = _with_params(strategy, values, params)
    runs = run_many([scenario], [strategy], values, seeds=None if seed is None else [seed], out=out,
                    _function="run", **keywords)
    return runs.runs[0]


def _with_params(spec: str, values: Mapping[str, Any] | None, params: Mapping[str, Any] | None) -> Mapping | None:
    """``values`` with the strategy's ``params`` as its ``strategy.<name>.<key>`` keys."""
    if params is None:
        return values
    if not isinstance(params, Mapping):
        raise ApiError(f"params = {params!r}: expected a mapping of the strategy's parameters, e.g. {{'kp': 1e-5}}")
    name = resolve(spec).name
    return {**(values or {}), **{f"strategy.{name}.{k}": v for k, v in params.items()}}


def run_many(
    scenarios: Any,
    strategies: Any = None,
    values: Mapping[str, Any] | None = None,
    *,
    seeds: Sequence[Any] | None = None,
    jobs: int = 1,
    engine: str = "run",
    out: Any = None,
    _function: str = "run_many",
    **keywords: Any,
) -> RunSet:
    """Run every strategy on every scenario (a sweep's file: its runs); return a :class:`RunSet`.

    Args:
        scenarios: one scenario or a list (each as :func:`run` takes it).
        strategies: one strategy or a list (as :func:`run` takes it); ``None``: the six built-ins
            (or a sweep's own runs).
        values: dotted scenario keys to change in every scenario (as :func:`run`).
        seeds: run every scenario once per seed (``scenario.seed``), whole numbers; ``None``: its own.
        jobs: worker processes (1: in this process). Under the ``spawn`` start method the script
            must guard its calls with ``if __name__ == "__main__":``.
        engine: ``"run"`` (one run after the other) or ``"batch"`` (a plant model's runs in
            lockstep: the same numbers, faster on the arms; ``docs/batch.md``).
        out: a folder (created where missing) for ``results.json``, ``results.csv`` and ``table.md``.
        **keywords: scenario keys by field name (as :func:`run`)."""
    with python_words():
        jobs = as_int(jobs, "jobs", 1, 256)
        if engine not in ("run", "batch"):
            raise ApiError(f"engine = {engine!r}: choose 'run' or 'batch'")
        check_main_guard(_function, jobs)
        specs = _plan(scenarios, strategies, dotted_values(values, keywords), seeds)
        if _function == "run" and len(specs) != 1:
            raise ApiError(f"scenario: a sweep of {len(specs)} runs; run it with run_many()")
        out_dir = None if out is None else out_folder(out)
        results = _execute(specs, jobs, engine)
        runs = tuple(RunResult.of(r) for r in results)
        if out_dir is not None:
            meta = {**environment_metadata(), "command": [f"fuzzy_foaic.{_function}"], "planned_runs": len(specs),
                    "complete": True, "strategies": {s: provenance(s) for s in dict.fromkeys(x.strategy for x in specs)}}
            with lock_output(out_dir, "out"):
                write_results(out_dir, [record_of(r) for r in results], meta)
        return RunSet(runs, out_dir)


def _plan(scenarios: Any, strategies: Any, values: dict, seeds: Sequence[Any] | None) -> list[RunSpec]:
    items = scenarios if isinstance(scenarios, (list, tuple)) else [scenarios]
    if not items:
        raise ApiError("scenarios = []: give at least one scenario")
    names = strategy_specs(strategies)
    specs: list[RunSpec] = []
    for i, item in enumerate(items):
        sc = with_values(as_scenario(item, "scenario" if len(items) == 1 else f"scenarios[{i}]"), values)
        for s in [None] if seeds is None else list(seeds):
            variant = sc if s is None else with_values(sc, {"scenario.seed": as_int(s, "seed")}, "seed")
            specs += expand_runs(variant, names)
    return check_plan(specs)


def _execute(specs: list[RunSpec], jobs: int, engine: str):
    if engine == "run":
        return run_many_engine(specs, jobs)
    out: list = [None] * len(specs)
    batches = lockstep_batches(specs, jobs)
    groups = [[specs[i] for i in idx] for idx in batches]
    if jobs <= 1 or len(batches) <= 1:
        done = map(run_lockstep, groups)
    else:
        with worker_pool(min(jobs, len(batches))) as pool:
            done = list(pool.map(run_lockstep, groups))
    for idx, results in zip(batches, done):
        for i, r in zip(idx, results):
            out[i] = r
    return out


@contextlib.contextmanager
def _folder(out: Any) -> Iterator[Path]:
    """``out`` (created where missing), or a temporary folder removed afterwards."""
    if out is not None:
        yield out_folder(out)
        return
    with tempfile.TemporaryDirectory(prefix="fuzzy-foaic-") as tmp:
        yield Path(tmp)


def run_study(
    study: Any,
    strategies: Any = None,
    values: Mapping[str, Any] | None = None,
    *,
    samples: int | None = None,
    jobs: int = 1,
    engine: str = "batch",
    out: Any = None,
    resume: bool = False,
) -> StudyResult:
    """Run a study (a shipped study's name such as ``"puma560-uncertainty"``, or a path); return
    its :class:`StudyResult` (the table, ``to_pandas()``, the summary, ``plot()``).

    Args:
        study: the study file (``[study]`` and ``[study.vary]`` on a scenario).
        strategies: as :func:`run_many`; ``None``: the study's own (default the six built-ins).
        values: dotted keys of the base scenario to change (as ``--set``).
        samples: ``N``, the base sample size (``study.samples`` otherwise), a whole number.
        jobs: worker processes; engine: ``"batch"`` (default) or ``"run"``: the same table.
        out: a folder (created where missing) for ``study.parquet``, ``summary.md``,
            ``summary.json`` and the figures; ``None``: a temporary folder, removed.
        resume: keep the rows of ``out``'s table and run only the missing ones."""
    from ..study import load_study, write_summary
    from ..study import run_study as run_study_engine

    with python_words():
        samples = None if samples is None else as_int(samples, "samples", 1, 65536)
        jobs = as_int(jobs, "jobs", 1, 256)
        check_main_guard("run_study", jobs)
        names = strategy_specs(strategies)
        path = as_study_path(study)
        loaded = load_study(path, samples=samples, strategies=names, overrides=dotted_values(values, {}))
        with _folder(out) as folder, lock_output(folder, "out"):
            plan, table = run_study_engine(loaded, folder, jobs=jobs, resume=resume, engine=engine)
            summary = write_summary(folder, plan, table)
        return StudyResult(loaded.name, table, summary, None if out is None else folder)


def run_tuning(
    strategies: Any,
    train: Any,
    test: Any,
    *,
    budget: int = 20,
    objective: str | None = None,
    seed: Any = 0,
    jobs: int = 1,
    engine: str = "batch",
    out: Any = None,
    values: Mapping[str, Any] | None = None,
) -> TuningResult:
    """Tune ``strategies`` with ``budget`` Optuna trials each on the ``train`` scenarios and
    compare default against tuned on the held-out ``test`` ones; return a :class:`TuningResult`.

    ``train`` and ``test``: a scenario, study file or folder, or a list of them (shipped names as
    ``fuzzy-foaic tune`` takes them: ``"tuning/train"``). ``objective``: a metric expression to
    minimize (default ``rms_error_pct + 0.5 * overshoot_pct``). ``seed``: the sampler's seed.
    ``out``: the folder (created; ``None``: a temporary one) of ``tuning.json``, ``comparison.md``,
    ``<strategy>.toml`` and the figures; a second call on the same folder resumes."""
    from ..tune.objective import DEFAULT_OBJECTIVE, parse_objective
    from ..tune.pipeline import run_tuning as run_tuning_engine
    from ..tune.tuner import Settings

    with python_words():
        names = strategy_specs(strategies) or []
        jobs = as_int(jobs, "jobs", 1, 256)
        check_main_guard("run_tuning", jobs)
        settings = Settings(parse_objective(objective or DEFAULT_OBJECTIVE), as_int(budget, "budget", 1, 100000),
                            as_int(seed, "seed"))
        sets = [[str(as_path(x, arg)) for x in (v if isinstance(v, (list, tuple)) else [v])]
                for v, arg in ((train, "train"), (test, "test"))]
        with _folder(out) as folder, lock_output(folder, "out"):
            outcome = run_tuning_engine(names, sets[0], sets[1], settings, folder, jobs=jobs, engine=engine,
                                        meta={"command": ["fuzzy_foaic.run_tuning"]},
                                        overrides=dotted_values(values, {}))
        best = {n: dict(s["best"]["params"]) for n, s in outcome.doc["strategies"].items()}
        return TuningResult(best, outcome.doc, folder)


def run_evaluation(
    strategy: Any = None,
    *,
    protocol: str = "v1",
    builtins: bool = False,
    baseline: Any = None,
    jobs: int = 1,
    engine: str = "batch",
    out: Any = None,
    resume: bool = False,
) -> EvaluationResult:
    """Evaluate ``strategy`` (as :func:`run` takes it, or a plug-in project's folder) under the
    protocol ``protocol`` (``"v1"``, ``"smoke"`` or a path) against the built-ins' results in
    ``baseline`` (default ``out``); ``builtins=True`` computes those. Returns the scorecard
    (:class:`EvaluationResult`); ``out`` (created where missing) receives ``scorecard.json``,
    ``scorecard.md``, ``scorecard.html`` and the figures (``docs/protocol.md``)."""
    from ..evaluate.cli import evaluate_command

    with python_words():
        jobs = as_int(jobs, "jobs", 1, 256)
        check_main_guard("run_evaluation", jobs)
        if strategy is None and not builtins:
            raise ApiError("strategy = None: give a strategy to evaluate, or builtins=True for the built-ins' results")
        specs = [] if strategy is None else [strategy if isinstance(strategy, str) else strategy_spec(strategy)]
        if specs and not Path(specs[0]).is_dir() and resolve(specs[0]).name in builtin_names():
            raise ApiError(f"strategy = {specs[0]!r}: a built-in; the built-ins' results come with builtins=True")
        folder = out_folder("results/evaluate" if out is None else out)
        args = argparse.Namespace(strategies=specs, protocol=str(protocol), builtins=bool(builtins),
                                  baseline=None if baseline is None else str(as_path(baseline, "baseline")),
                                  executor="local", address=None, jobs=jobs, engine=engine, out=str(folder),
                                  resume=bool(resume), backend="mujoco", device=None, graph=None,
                                  deterministic=None)  # the command line's defaults
        if evaluate_command(args) != 0:
            raise RuntimeError(f"run_evaluation: the evaluation stopped; out = {str(folder)!r} keeps what finished "
                               "(resume=True continues)")
        card = json.loads((folder / "scorecard.json").read_text(encoding="utf-8"))
        return EvaluationResult(card, folder)
