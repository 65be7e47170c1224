"""The benchmark: every run of the chosen scenarios, in a process pool, with result files.

Runs are independent; they go to ``--jobs`` worker processes. After each
finished run the three result files are rewritten atomically, so an
interrupted bench keeps every finished run and never a half-written file.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from ..assets import scenarios_dir
from ..scenario import Scenario, scenario_parameters
from .loop import RunResult, RunSpec, expand_runs, run, strategy_kwargs
from .results import environment_metadata, markdown_tables, write_results


def default_scenarios() -> list[Path]:
    """Every scenario file directly in ``scenarios/`` (sweeps live in ``scenarios/sweeps/``)."""
    return sorted(scenarios_dir().glob("*.toml"))


def resolve_scenario(name: str) -> Path:
    """A path, or a scenario name in ``scenarios/`` (``onedof-sine``) or ``scenarios/sweeps/``."""
    p = Path(name)
    if p.exists():
        return p
    folder = scenarios_dir()
    stem = name[:-5] if name.endswith(".toml") else name
    for candidate in (folder / f"{stem}.toml", folder / "sweeps" / f"{stem}.toml"):
        if candidate.is_file():
            return candidate
    return p  # load_scenario reports it missing


def record_of(result: RunResult) -> dict:
    """The JSON record of one run: what ran, with every resolved parameter, and what it gave."""
    spec = result.spec
    sc = spec.scenario
    return {
        "plant": sc.plant.model,
        "scenario": sc.name,
        "description": sc.description,
        "source": sc.source,
        "strategy": result.strategy_name,
        "strategy_spec": spec.strategy,
        "label": spec.label,
        "seed": sc.seed,
        "overrides": dict(sc.overrides),
        "sweep_overrides": dict(spec.overrides),
        "scenario_parameters": scenario_parameters(sc),
        "strategy_parameters": result.strategy_parameters,
        "signals": list(result.signal_names),
        "metrics": result.metrics,
        "stop_reason": result.stop_reason,
        "mujoco_warnings": result.warnings,
    }


def check_plan(specs: list[RunSpec]) -> None:
    """Resolve every run's strategy and validate its parameters, before any run starts
    (a bad plug-in or ``[strategy.<name>]`` table is a one-line error, not a failed worker)."""
    seen = set()
    for spec in specs:
        key = (id(spec.scenario), spec.strategy)
        if key not in seen:
            seen.add(key)
            strategy_kwargs(spec.strategy, spec.scenario)


def _run_record(spec: RunSpec) -> dict:
    return record_of(run(spec))


def _run_full(spec: RunSpec):
    """A run with its traces and scene, for the recordings."""
    result = run(spec, capture_scene=True)
    return record_of(result), result


PLANT_ORDER = ("onedof", "puma560", "ur5", "panda")


def plan(scenarios: list[Scenario], strategies: list[str] | None) -> list[RunSpec]:
    """The runs of the scenarios, grouped by plant (1-DOF, then each arm), in file order within."""
    rank = {p: i for i, p in enumerate(PLANT_ORDER)}
    ordered = sorted(scenarios, key=lambda sc: rank.get(sc.plant.model, len(rank)))  # stable
    specs = [spec for sc in ordered for spec in expand_runs(sc, strategies)]
    check_plan(specs)
    return specs


def run_bench(
    specs: list[RunSpec],
    out_dir: Path | None,
    jobs: int,
    progress: bool = False,
    on_record: Callable[[dict], None] | None = None,
    command: list[str] | None = None,
    on_result: Callable[[int, RunResult], None] | None = None,
) -> list[dict]:
    """Run ``specs``; write the result files to ``out_dir`` after each one; return the records
    in plan order. With ``on_result``, each run also keeps its traces and scene
    (for the recordings) and is handed over as ``(plan index, result)``."""
    meta = environment_metadata()
    meta["command"] = command or sys.argv
    meta["planned_runs"] = len(specs)
    order = {id(s): i for i, s in enumerate(specs)}
    done: dict[int, dict] = {}
    bar = _progress_bar(len(specs), progress)

    def finished(i: int, out) -> None:
        if on_result is not None:
            rec, result = out
            on_result(i, result)
        else:
            rec = out
        done[i] = rec
        if on_record:
            on_record(rec)
        if out_dir is not None:
            write_results(out_dir, [done[k] for k in sorted(done)], {**meta, "complete": len(done) == len(specs)})
        if bar is not None:
            bar.set_postfix_str(f"{rec['scenario']} {rec['label']}", refresh=False)
            bar.update(1)

    try:
        work = _run_full if on_result is not None else _run_record
        if jobs <= 1 or len(specs) <= 1:
            for spec in specs:
                finished(order[id(spec)], work(spec))
        else:
            with _pool(jobs) as pool:
                futures = {pool.submit(work, spec): order[id(spec)] for spec in specs}
                for fut in as_completed(futures):
                    finished(futures[fut], fut.result())
    finally:
        if bar is not None:
            bar.close()
    return [done[k] for k in sorted(done)]


def run_many(specs: list[RunSpec], jobs: int) -> list[RunResult]:
    """Run ``specs`` (in a pool when ``jobs > 1``); the results with their traces, in order."""
    if jobs <= 1 or len(specs) <= 1:
        return [run(spec) for spec in specs]
    with _pool(jobs) as pool:
        return list(pool.map(run, specs))


START_METHOD_ENV = "FUZZY_FOAIC_START_METHOD"
"""Environment variable naming the multiprocessing start method (``fork``, ``spawn``, ``forkserver``)."""


def _pool(jobs: int) -> ProcessPoolExecutor:
    """Worker processes; forked where the platform can (the parent's imports are reused), or the
    start method named by ``FUZZY_FOAIC_START_METHOD``. Workers resolve strategies by name."""
    methods = multiprocessing.get_all_start_methods()
    method = os.environ.get(START_METHOD_ENV) or ("fork" if "fork" in methods else "spawn")
    if method not in methods:
        raise ValueError(f"{START_METHOD_ENV} = {method!r} is not allowed: choose one of {', '.join(methods)}")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context(method))


def default_jobs() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def _progress_bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)


