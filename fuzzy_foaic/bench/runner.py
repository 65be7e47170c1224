"""The benchmark: every run of the chosen scenarios, in a process pool, with result files.

Runs are independent; they go to ``--jobs`` worker processes
(:class:`~fuzzy_foaic.bench.pool.WorkerPool`).
The three result files are rewritten atomically as runs finish, so an
interrupted bench keeps every finished run and never a half-written file.

Faults:

* SIGINT or SIGTERM (inside :func:`stop_on_signals`) raise :class:`Interrupted`:
  queued runs are cancelled, the workers killed, the files rewritten with the
  finished runs and ``complete: false``; the command exits ``128 + signal``.
* Workers never outlive the bench: they die with it (Linux ``PR_SET_PDEATHSIG``,
  plus a watchdog thread on the parent's pid everywhere) and ignore SIGINT (the
  bench stops them).
* A strategy that raises (a plug-in's bug) or returns a non-number fails its run only
  (``stop_reason`` ``strategy_error: ...``, :func:`~fuzzy_foaic.bench.loop.run`); the bench
  goes on. Bad names and ``[strategy.<name>]`` tables (a misspelled one included) are refused
  by :func:`plan` before any run.
* A worker that dies on its own (killed, out of memory) fails the bench with
  :class:`WorkerLost`; an error writing the result files is an
  :class:`~fuzzy_foaic.bench.results.OutputError` naming the file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import pickle
import sys
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from .._threads import physics_threads
from ..control.registry import provenance
from ..scenario import Scenario, scenario_parameters
from .construct import check_factory_takes, check_strategy_tables, distinct_strategies, planned_strategy
from .faults import BenchError, Interrupted, SignalState, WorkerLost, stop_on_signals
from .lookup import default_scenarios, resolve_scenario, scenario_names
from .loop import expand_runs, run
from .pool import JOBS_PER_CORE, START_METHOD_ENV, WorkerPool, default_jobs, max_jobs, worker_pool
from .records import RunResult, RunSpec
from .results import OutputError, environment_metadata, write_results

__all__ = [  # what the bench offers here, the pool, the faults and the look-up included (their modules' own)
    "BenchError",
    "Interrupted",
    "JOBS_PER_CORE",
    "START_METHOD_ENV",
    "SignalState",
    "WorkerLost",
    "WorkerPool",
    "check_plan",
    "default_jobs",
    "default_scenarios",
    "lockstep_batches",
    "max_jobs",
    "plan",
    "record_of",
    "resolve_scenario",
    "run_bench",
    "run_many",
    "scenario_names",
    "stop_on_signals",
]


# ----------------------------------------------------------------------------- records and plan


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
        "strategy_source": provenance(spec.strategy),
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


def check_plan(specs: list[RunSpec]) -> list[RunSpec]:
    """Resolve every run's strategy and validate its parameters, before any run starts
    (a bad plug-in or ``[strategy.<name>]`` table is a one-line error, not a failed worker);
    returns the runs each with its strategy's validated ``Params`` (:attr:`RunSpec.params`,
    what the run builds it from, not validated again).

    Per scenario, also every ``[strategy.<name>]`` table that none of its runs reads: a name
    that is no strategy (a misspelling) is refused, a built-in's table validated
    (:func:`~fuzzy_foaic.bench.construct.check_strategy_tables`). A factory without ``Params`` must
    take its table's keys. Nothing is built: a plug-in's own code runs only in the runs. Two
    strategies of one name, or a plug-in under a built-in's name, are refused
    (:func:`~fuzzy_foaic.bench.construct.distinct_strategies`)."""
    distinct_strategies(spec.strategy for spec in specs)
    validated: dict[tuple[int, str], Any] = {}
    running: dict[int, tuple[Scenario, set[str]]] = {}
    planned = []
    for spec in specs:
        sc = spec.scenario
        key = (id(sc), spec.strategy)
        if key not in validated:
            name, factory, kwargs, params = planned_strategy(spec)
            check_factory_takes(name, factory, kwargs, params, sc.timing.period_s)
            running.setdefault(id(sc), (sc, set()))[1].add(spec.strategy)
            validated[key] = params if _travels(params) else None  # else the run validates them again
        params = validated[key]
        planned.append(spec if spec.params is not None or params is None else dataclasses.replace(spec, params=params))
    for sc, strategies in running.values():
        check_strategy_tables(sc, strategies)
    return planned


def _travels(params: Any) -> bool:
    """Whether ``params`` can go to a worker process with its run (pickled: a ``Params`` class
    defined inside a function cannot)."""
    try:
        pickle.dumps(params)
    except Exception:  # any failure to pickle: the run takes them from its scenario
        return False
    return True


def _run_record(spec: RunSpec) -> dict:
    return record_of(run(spec))


def _run_records_lockstep(specs: list[RunSpec], backend: str = "mujoco", threads: int = 1) -> list[dict]:
    """The records of a batch of runs stepped in lockstep (:func:`fuzzy_foaic.bench.batch.run_lockstep`,
    its MuJoCo batches on ``threads`` threads)."""
    from .batch import run_lockstep

    return [record_of(r) for r in run_lockstep(specs, backend=backend, threads=threads)]


def lockstep_batches(specs: list[RunSpec], jobs: int) -> list[list[int]]:
    """``specs`` (their plan indices) in lockstep batches: the runs of one plant model and control
    period together, each group cut into ``jobs`` batches (or fewer, of 256 runs at most)."""
    groups: dict[tuple, list[int]] = {}
    for i, spec in enumerate(specs):
        groups.setdefault((spec.scenario.plant.model, spec.scenario.timing.period_s), []).append(i)
    out = []
    for members in groups.values():
        count = max(1, min(len(members), max(jobs, -(-len(members) // 256))))
        size = -(-len(members) // count)
        out += [members[k : k + size] for k in range(0, len(members), size)]
    return out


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
    return check_plan(specs)


# ----------------------------------------------------------------------------- the bench


class ResultFilesError(OutputError):
    """The result files themselves cannot be written (so the bench cannot record why it stopped)."""


class _ResultFiles:
    """Rewrites the result files as runs finish, at most about 5 % of the time spent writing
    (a write is skipped while the last one took over 1/20 of the time since), always at the end."""

    def __init__(self, out_dir: Path | None, meta: dict, planned: int) -> None:
        self.out_dir, self.meta, self.planned = out_dir, meta, planned
        self._last_end = -float("inf")
        self._last_cost = 0.0
        self._written = -1

    def update(self, done: dict[int, dict], force: bool = False, **extra) -> None:
        if self.out_dir is None:
            return
        now = time.monotonic()
        if not force and len(done) < self.planned and now - self._last_end < 20.0 * self._last_cost:
            return
        if force and not extra and self._written == len(done):
            return
        meta = {**self.meta, "complete": len(done) == self.planned, **extra}
        try:
            write_results(self.out_dir, [done[k] for k in sorted(done)], meta)
        except OSError as exc:
            where = getattr(exc, "filename2", None) or exc.filename or self.out_dir
            raise ResultFilesError(
                f"{where}: cannot write the results ({exc.strerror or exc}); the bench stopped after "
                f"{len(done)} of {self.planned} runs"
            ) from None
        self._last_end = time.monotonic()
        self._last_cost = self._last_end - now
        self._written = len(done)


def _dispatch(specs: list[RunSpec], jobs: int, engine: str, backend: str, work, finished) -> None:
    """Run ``specs`` (``work`` per run, or lockstep batches with ``engine = "batch"``) in this
    process or on ``jobs`` workers, handing each record to ``finished(plan index, record)``."""
    if engine == "batch":
        batches = lockstep_batches(specs, jobs)
        if jobs <= 1 or len(batches) <= 1:
            for idx in batches:
                for i, rec in zip(idx, _run_records_lockstep([specs[i] for i in idx], backend, physics_threads(1))):
                    finished(i, rec)
        else:
            with worker_pool(min(jobs, len(batches))) as pool:
                share = physics_threads(min(jobs, len(batches)))
                futures = {
                    pool.submit(_run_records_lockstep, [specs[i] for i in idx], backend, share): idx for idx in batches
                }
                for fut in as_completed(futures):
                    for i, rec in zip(futures[fut], fut.result()):
                        finished(i, rec)
    elif jobs <= 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            finished(i, work(spec))
    else:
        with worker_pool(min(jobs, len(specs))) as pool:
            futures = {pool.submit(work, spec): i for i, spec in enumerate(specs)}
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())


def run_bench(
    specs: list[RunSpec],
    out_dir: Path | None,
    jobs: int,
    progress: bool = False,
    on_record: Callable[[dict], None] | None = None,
    command: list[str] | None = None,
    on_result: Callable[[int, RunResult], None] | None = None,
    engine: str = "run",
    backend: str = "mujoco",
) -> list[dict]:
    """Run ``specs``; keep the result files in ``out_dir`` up to date; return the records in plan
    order. With ``on_result``, each run also keeps its traces and scene (for the recordings) and
    is handed over as ``(plan index, result)`` as soon as it finishes. ``engine = "batch"`` (not
    with ``on_result``) runs the plan in lockstep batches, one plant model each
    (:func:`lockstep_batches`): the same records but the wall-clock metrics (``docs/batch.md``);
    ``backend`` its physics (``mujoco``, ``warp:cpu|cuda``: ``docs/warp.md``; a device's runs in this
    process, whatever ``jobs``).

    On an exception (an :class:`Interrupted` signal, a :class:`WorkerLost`, an error in a
    callback) the workers are killed, the files rewritten with the finished runs
    (``complete: false``, ``stopped_by``) and the exception goes on."""
    meta = environment_metadata()
    meta["command"] = command or sys.argv
    meta["planned_runs"] = len(specs)
    meta["backend"] = backend
    meta["strategies"] = {s: provenance(s) for s in dict.fromkeys(spec.strategy for spec in specs)}
    files = _ResultFiles(out_dir, meta, len(specs))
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
        files.update(done)
        if bar is not None:
            bar.set_postfix_str(f"{rec['scenario']} {rec['label']}", refresh=False)
            bar.update(1)

    work = _run_full if on_result is not None else _run_record
    if backend != "mujoco":  # one process drives a device (no worker forked after CUDA started)
        jobs = 1
    try:
        _dispatch(specs, jobs, engine if on_result is None else "run", backend, work, finished)
    except BaseException as exc:
        stopped = exc.args[0] if isinstance(exc, Interrupted) else f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, ResultFilesError):  # anything else that stops the bench is recorded
            with contextlib.suppress(OutputError):
                files.update(done, force=True, stopped_by=stopped)
        if isinstance(exc, Interrupted):
            exc.kept = (out_dir, len(done), len(specs))
        raise
    finally:
        if bar is not None:
            bar.close()
    files.update(done, force=True)
    return [done[k] for k in sorted(done)]


def run_many(specs: list[RunSpec], jobs: int, on_result: Callable[[RunResult], None] | None = None) -> list[RunResult]:
    """Run ``specs`` (in a pool when ``jobs > 1``); the results with their traces, in order.
    ``on_result`` is called with each result as it comes back (in order), e.g. for a progress bar."""
    out = []
    if jobs <= 1 or len(specs) <= 1:
        results = map(run, specs)
        for result in results:
            out.append(result)
            if on_result is not None:
                on_result(result)
        return out
    with worker_pool(min(jobs, len(specs))) as pool:
        for result in pool.map(run, specs):
            out.append(result)
            if on_result is not None:
                on_result(result)
    return out


def _progress_bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)
