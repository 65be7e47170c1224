"""Running a study: every (sample, strategy) row, in batches, on the local process pool or on Ray.

A batch is a list of rows run one after the other by one worker (a Ray task or a
pool job), so that the per-task overhead (~1 ms on Ray) stays small against the
runs (~0.1 s on the 1-DOF). Each row depends only on its scenario (its seed
included), so the results are the same on one core, many, or a Ray cluster.

A study's rows hold no scenario: a batch carries its samples' values and seeds
(:class:`~.sampler.Draw`), and the worker that runs it builds and validates each
sample's scenario (:func:`~.sampler.build_scenario`) and lets it go after the
batch; a few batches per worker are in flight at a time. A sample that does not
give a valid scenario stops the study with its one-line error; the rows that
finished before are in the table, as after an interrupt.

``DIR/study.parquet`` is rewritten atomically (a temporary file and a rename) as
batches finish; ``resume`` reads it back and runs only the missing rows. The
rows are always written in plan order (sample, then strategy), so an
interrupted and resumed study ends with the same file as an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path
from typing import Any

import numpy as np

from .._threads import physics_threads, share, thread_environment
from ..bench.loop import run
from ..bench.records import RunResult, RunSpec
from ..bench.results import OutputError, atomic_file
from ..scenario import ScenarioError
from .columns import RESULT_COLUMNS, RESULT_METRICS
from .plan import Plan, Row, batches, built, make_plan
from .spec import Study

TABLE_NAME = "study.parquet"
META_KEY = b"fuzzy_foaic.study"


class StudyRunError(RuntimeError):
    """The executor failed (a Ray cluster cannot be reached, a worker died)."""


ENGINES = ("batch", "run")
"""``batch``: the rows of a batch in lockstep (:func:`fuzzy_foaic.bench.batch.run_lockstep`, the
default: faster); ``run``: one :func:`fuzzy_foaic.bench.loop.run` after the other. The same numbers
(``docs/batch.md``)."""


def run_row(row: Row) -> dict:
    """Simulate one row: its metrics (wall-clock ones left out), ``stable``, ``contact_lost``
    (``f_e <= 0`` at some period of the tracking stage), ``failed`` (unstable, never in contact,
    or contact lost) and ``stop_reason``.

    A strategy that raises (or gives a non-number) is a failed row like an unstable one
    (``stable`` false, ``stop_reason`` ``"strategy_error: ..."``, :func:`fuzzy_foaic.bench.loop.run`),
    never an exception that would stop the study; ``KeyboardInterrupt`` goes on."""
    row = built([row])[0]
    return _record(row, run(RunSpec(row.strategy, row.spec, row.scenario, params=row.params)))


def _record(row: Row, result: RunResult) -> dict:
    """The study's record of ``row`` from its run's result (:func:`run_row`)."""
    m = result.metrics
    t, f_e = result.traces["t"], result.traces["f_e"]
    tracking = t >= row.scenario.timing.contact_stage_s
    contact_lost = bool(np.any(f_e[tracking] <= 0.0)) if tracking.any() else False
    out: dict[str, Any] = {"sample": row.sample, "strategy": row.strategy}
    for name in RESULT_METRICS:
        value = m.get(name)
        out[name] = None if value is None else float(value)
    out["stable"] = bool(m["stable"])
    out["contact_lost"] = contact_lost
    out["failed"] = (not out["stable"]) or m.get("contact_time_s") is None or contact_lost
    out["stop_reason"] = result.stop_reason
    return out


def run_batch(rows: list[Row], engine: str = "batch", backend: str = "mujoco", threads: int = 1) -> list[dict]:
    """Run a batch of rows (one pool job or one Ray task): in lockstep (``engine = "batch"``, the rows
    grouped by control period; ``backend`` its physics, ``docs/warp.md``; ``threads`` those of its
    MuJoCo batches) or one after the other (``"run"``); the records in the rows' order.
    A drawn sample's scenario is built here, for this batch only (:func:`built`)."""
    rows = built(rows)
    if engine == "run":
        return [run_row(r) for r in rows]
    from ..bench.batch import run_lockstep

    by_period: dict[float, list[int]] = {}
    for i, r in enumerate(rows):
        by_period.setdefault(r.scenario.timing.period_s, []).append(i)
    out: list[dict | None] = [None] * len(rows)
    for idx in by_period.values():
        specs = [RunSpec(rows[i].strategy, rows[i].spec, rows[i].scenario, params=rows[i].params) for i in idx]
        results = run_lockstep(specs, traces=False, backend=backend, threads=threads)
        for i, result in zip(idx, results):
            out[i] = _record(rows[i], result)
    return out  # type: ignore[return-value]


def check_engine(engine: str) -> None:
    if engine not in ENGINES:
        raise ScenarioError(f"--engine {engine!r} is not allowed: choose {' or '.join(ENGINES)}")


# ----------------------------------------------------------------------------- the table


def _column_type(values: list):
    import pyarrow as pa

    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def _cell(value, kind):
    import pyarrow as pa

    if kind == pa.float64():
        return float(value)
    if kind == pa.string():
        return value if isinstance(value, str) else json.dumps(value)
    return value


def build_table(plan: Plan, done: dict[tuple[int, str], dict]):
    """The pyarrow table of the finished rows, in plan order: ``sample``, ``strategy``, ``seed``,
    the varied keys (named by their dotted key), the metrics, ``stable``, ``contact_lost``,
    ``failed``, ``stop_reason``."""
    import pyarrow as pa

    keys = plan.study.keys
    values = plan.columns()
    key_types = {k: _column_type(values[k]) for k in keys}
    seeds = plan.samples.seeds
    cols: dict[str, list] = {name: [] for name in ("sample", "strategy", "seed", *keys, *RESULT_COLUMNS)}
    for i in range(len(plan.samples)):
        for name in plan.strategies:
            rec = done.get((i, name))
            if rec is None:
                continue
            cols["sample"].append(i)
            cols["strategy"].append(name)
            cols["seed"].append(int(seeds[i]))
            for k in keys:
                cols[k].append(_cell(values[k][i], key_types[k]))
            for name in RESULT_COLUMNS:
                cols[name].append(rec[name])
    fields = [pa.field("sample", pa.int64()), pa.field("strategy", pa.string()), pa.field("seed", pa.int64())]
    fields += [pa.field(k, key_types[k]) for k in keys]
    fields += [pa.field(m, pa.float64()) for m in RESULT_METRICS]
    fields += [pa.field(c, pa.bool_()) for c in ("stable", "contact_lost", "failed")]
    fields += [pa.field("stop_reason", pa.string())]
    meta = {
        META_KEY: json.dumps(
            {
                "fingerprint": plan.fingerprint,
                "study": plan.study.name,
                "source": plan.study.source,
                "planned_rows": len(plan.samples) * len(plan.strategies),
                "strategies": list(plan.strategies),
                "varied": list(keys),
            },
            sort_keys=True,
        ).encode()
    }
    schema = pa.schema(fields, metadata=meta)
    return pa.table({f.name: pa.array(cols[f.name], type=f.type) for f in fields}, schema=schema)


def write_table(path: Path, table) -> None:
    """Write the parquet file atomically (temporary file beside it, then a rename)."""
    import pyarrow.parquet as pq

    try:
        with atomic_file(path, "wb") as fh:
            pq.write_table(table, fh)
    except OSError as exc:
        raise OutputError(f"--out {path.parent}: cannot write {path.name} ({exc.strerror or exc})") from None


def read_done(path: Path, plan: Plan) -> dict[tuple[int, str], dict]:
    """The finished rows of an earlier (interrupted) run of the same study, for ``--resume``."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return {}
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises its own error types for a damaged file
        raise OutputError(f"--resume: {path} is not a readable study table ({exc})") from None
    meta = (table.schema.metadata or {}).get(META_KEY)
    info = json.loads(meta) if meta else {}
    if info.get("fingerprint") != plan.fingerprint:
        raise OutputError(
            f"--resume: {path} holds another study (or other samples, strategies or scenario): "
            "choose another --out, or drop --resume to start again"
        )
    rows = table.to_pylist()
    return {(r["sample"], r["strategy"]): r for r in rows if plan.holds(r["sample"], r["strategy"])}


# ----------------------------------------------------------------------------- executors


IN_FLIGHT = 4
"""Batches dispatched at a time per worker (about all of a small study's, :func:`batches`; enough to
keep the workers busy while the table is rewritten): a study's samples are drawn only for these
(:meth:`Plan.bind`)."""


def run_local(
    rows: list[Row],
    jobs: int,
    on_batch: Callable[[list[dict]], None],
    engine: str = "batch",
    plan: Plan | None = None,
    backend: str = "mujoco",
) -> None:
    """Run the rows in this process (``jobs == 1``) or in batches in the bench's process pool,
    :data:`IN_FLIGHT` batches per worker at a time. ``plan``: the study whose rows these are
    (their samples drawn as their batches are dispatched); without, each row holds its scenario.
    A device backend (``warp:...``) runs in this process whatever ``jobs``: one process drives a
    device, its worlds in as few batches as fit (no worker forked after CUDA started). The MuJoCo
    batches of each process take its share of the cores (:func:`~fuzzy_foaic._threads.physics_threads`)."""
    if backend != "mujoco":
        jobs = 1
    work = batches(rows, jobs, engine=engine, longest=plan.longest(rows) if plan and rows else None, backend=backend)
    bind = plan.bind if plan is not None else list
    if jobs <= 1 or len(work) <= 1:
        for b in work:
            on_batch(run_batch(bind(b), engine, backend, physics_threads(1)))
        return
    from ..bench.runner import worker_pool

    with worker_pool(jobs) as pool:
        queue = iter(work)
        pending: set = set()
        try:
            while True:
                while len(pending) < IN_FLIGHT * jobs and (b := next(queue, None)) is not None:
                    pending.add(pool.submit(run_batch, bind(b), engine, backend, physics_threads(jobs)))
                if not pending:
                    break
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    on_batch(fut.result())
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


def run_ray(
    rows: list[Row],
    jobs: int,
    address: str | None,
    on_batch: Callable[[list[dict]], None],
    engine: str = "batch",
    plan: Plan | None = None,
    backend: str = "mujoco",
) -> None:
    """Run the rows as Ray tasks (batches, about four per CPU of the cluster). With ``address`` (``auto``, ``ray://host:10001``, ``host:6379``)
    join that cluster; without, use the Ray instance this process already has, or start a local one
    with ``jobs`` CPUs (shut down at the end). :data:`IN_FLIGHT` tasks per CPU at a time; ``plan``
    as for :func:`run_local`. A sample's scenario error in a task is that :class:`ScenarioError`."""
    try:
        import ray
    except ImportError:
        raise StudyRunError("--executor ray: Ray is not installed (pip install 'fuzzy_foaic[ray]')") from None
    started = False
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False, runtime_env=_ray_env())
            else:
                ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False, runtime_env=_ray_env())
        except Exception as exc:  # ConnectionError, RuntimeError, ValueError from Ray
            where = f"--address {address}" if address else "a local Ray instance"
            raise StudyRunError(f"--executor ray: cannot start or join {where} ({_first_line(exc)})") from None
        started = True
    remote = ray.remote(max_retries=0)(run_batch)
    refs: list = []
    try:
        cpus = int(ray.cluster_resources().get("CPU", jobs))
        longest = plan.longest(rows) if plan and rows else None
        queue = iter(batches(rows, cpus, engine=engine, longest=longest, backend=backend))
        bind = plan.bind if plan is not None else list
        pending: list = []
        while True:
            while len(pending) < IN_FLIGHT * max(1, cpus) and (b := next(queue, None)) is not None:
                refs.append(remote.remote(bind(b), engine, backend))
                pending.append(refs[-1])
            if not pending:
                break
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                try:
                    out = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    cause = getattr(exc, "cause", None)
                    if isinstance(cause, ScenarioError):  # a sample's scenario, built in the task
                        raise ScenarioError(str(cause)) from None
                    raise StudyRunError(f"--executor ray: a task failed ({_first_line(exc)})") from None
                on_batch(out)
    except BaseException:
        _cancel_unfinished(ray, refs)
        raise
    finally:
        if started:
            ray.shutdown()


def _cancel_unfinished(ray, refs: list) -> None:
    """Force-cancel the tasks of ``refs`` that have not finished. A finished one is left alone:
    Ray aborts the driver when a cancellation races with a task's completion ("Tried to complete
    task that was not pending", ray-project/ray#54785), so only the unfinished are asked, which
    narrows that window to the tasks finishing at this very moment."""
    try:
        _, refs = ray.wait(refs, num_returns=len(refs), timeout=0)
    except Exception:  # Ray already shutting down: cancel what was sent
        pass
    for ref in refs:
        try:
            ray.cancel(ref, force=True)
        except Exception:  # finished meanwhile
            pass


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[-1] if text else type(exc).__name__


# ----------------------------------------------------------------------------- the study


def run_study(
    study: Study,
    out_dir: Path,
    executor: str = "local",
    jobs: int = 1,
    address: str | None = None,
    resume: bool = False,
    progress: bool = False,
    write_every_s: float = 0.0,
    on_rows: Callable[[int, int], None] | None = None,
    engine: str = "batch",
    backend: str = "mujoco",
) -> tuple[Plan, Any]:
    """Run every missing row of ``study``; keep ``out_dir/study.parquet`` up to date; return
    the plan and the final table. The table is rewritten after each finished batch (at most every
    ``write_every_s`` seconds) and at the end, interrupted or not. ``on_rows(done, total)`` is
    called after each batch. ``engine``: :data:`ENGINES` (the same table either way). ``backend``:
    the batched engine's physics (``mujoco``, ``warp:cpu``, ``warp:cuda``; ``docs/warp.md``): a
    table of another backend is not resumed (its fingerprint differs)."""
    if executor not in ("local", "ray"):
        raise ScenarioError(f"--executor {executor!r} is not allowed: choose local or ray")
    if address and executor != "ray":
        raise ScenarioError("--address: only with --executor ray")
    check_engine(engine)
    plan = make_plan(study)
    from ..bench.batch import check_engine_backend  # the simulators load with the runs, as run_batch's

    check_engine_backend(engine, backend)
    if backend != "mujoco":  # float32 physics: other numbers, never mixed with the mujoco backend's on --resume
        plan.fingerprint = hashlib.sha256(f"{plan.fingerprint} backend={backend}".encode()).hexdigest()
    path = out_dir / TABLE_NAME
    done = read_done(path, plan) if resume else {}
    rows = [r for r in plan.rows() if (r.sample, r.strategy) not in done]
    plan.ran = len(rows)
    total = len(plan.samples) * len(plan.strategies)
    bar = _progress_bar(total, len(done), progress)
    last = [time.monotonic()]

    def flush() -> None:
        write_table(path, build_table(plan, done))
        last[0] = time.monotonic()

    def on_batch(records: Iterable[dict]) -> None:
        n = 0
        for rec in records:
            done[(rec["sample"], rec["strategy"])] = rec
            n += 1
        if time.monotonic() - last[0] >= write_every_s:
            flush()
        if bar is not None:
            bar.update(n)
        if on_rows is not None:
            on_rows(len(done), total)

    flush()  # the (possibly empty) table exists from the start: the folder is writable
    try:
        if not rows:
            pass
        elif executor == "local":
            run_local(rows, jobs, on_batch, engine, plan=plan, backend=backend)
        else:
            run_ray(rows, jobs, address, on_batch, engine, plan=plan, backend=backend)
    except BaseException as exc:
        exc.study_rows = (path, len(done), total)  # what the table keeps, for the interrupt message
        raise
    finally:
        flush()
        if bar is not None:
            bar.close()
    return plan, build_table(plan, done)


def _progress_bar(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", file=sys.stderr, dynamic_ncols=True)


def _ray_env() -> dict:
    """Ray's workers: their BLAS/OpenMP threads limited before NumPy loads there (:mod:`fuzzy_foaic._threads`)."""
    return {"env_vars": thread_environment(share())}
