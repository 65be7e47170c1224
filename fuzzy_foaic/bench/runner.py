"""The benchmark: every run of the chosen scenarios, in a process pool, with result files.

Runs are independent; they go to ``--jobs`` worker processes (:class:`WorkerPool`).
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

import collections
import contextlib
import ctypes
import difflib
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import CancelledError, Executor, Future, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from ..assets import scenarios_dir
from ..scenario import Scenario, ScenarioError, scenario_parameters
from .loop import (
    RunResult,
    RunSpec,
    check_factory_takes,
    check_strategy_tables,
    expand_runs,
    run,
    strategy_kwargs,
)
from .results import OutputError, environment_metadata, write_results

# ----------------------------------------------------------------------------- scenarios


def default_scenarios() -> list[Path]:
    """Every scenario file directly in ``scenarios/`` (sweeps live in ``scenarios/sweeps/``)."""
    return sorted(scenarios_dir().glob("*.toml"))


def scenario_names() -> list[str]:
    """The shipped scenarios as ``fuzzy-foaic list`` prints them (``onedof-constant.toml``,
    ``sweeps/onedof-alpha.toml``)."""
    folder = scenarios_dir()
    files = default_scenarios() + sorted((folder / "sweeps").glob("*.toml"))
    return [p.relative_to(folder).as_posix() for p in files]


def resolve_scenario(name: str) -> Path:
    """A scenario file: a path, or a shipped scenario by name, with or without ``.toml`` and the
    ``scenarios/`` folder (``onedof-sine``, ``onedof-sine.toml``, ``scenarios/onedof-sine.toml``,
    ``sweeps/onedof-alpha``). An unknown name is a :class:`ScenarioError` naming the close matches."""
    p = Path(name)
    if p.is_file():
        return p
    folder = scenarios_dir()
    stem = name.replace("\\", "/")
    for prefix in ("./", "scenarios/"):
        if stem.startswith(prefix):
            stem = stem[len(prefix):]
    stem = stem[:-5] if stem.endswith(".toml") else stem
    known = scenario_names()
    if f"{stem}.toml" in known:
        return folder / f"{stem}.toml"
    if f"sweeps/{stem}.toml" in known:
        return folder / "sweeps" / f"{stem}.toml"
    if p.exists():
        what = "a folder" if p.is_dir() else "not a regular file (a pipe or device)"
        raise ScenarioError(f"{name}: {what}, not a scenario file")
    spellings = {k[:-5]: k for k in known} | {k[:-5].rsplit("/", 1)[-1]: k for k in known}
    close = difflib.get_close_matches(stem, list(spellings), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(dict.fromkeys(spellings[c][:-5] for c in close))}?" if close else ""
    raise ScenarioError(f"{name}: scenario file not found, nor a scenario of `fuzzy-foaic list`{hint}")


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
    (a bad plug-in or ``[strategy.<name>]`` table is a one-line error, not a failed worker).

    Per scenario, also every ``[strategy.<name>]`` table that none of its runs reads: a name
    that is no strategy (a misspelling) is refused, a built-in's table validated
    (:func:`~fuzzy_foaic.bench.loop.check_strategy_tables`). A factory without ``Params`` must
    take its table's keys. Nothing is built: a plug-in's own code runs only in the runs."""
    seen = set()
    running: dict[int, tuple[Scenario, set[str]]] = {}
    for spec in specs:
        sc = spec.scenario
        key = (id(sc), spec.strategy)
        if key not in seen:
            seen.add(key)
            name, factory, kwargs, params = strategy_kwargs(spec.strategy, sc)
            check_factory_takes(name, factory, kwargs, params, sc.timing.period_s)
            running.setdefault(id(sc), (sc, set()))[1].add(spec.strategy)
    for sc, strategies in running.values():
        check_strategy_tables(sc, strategies)


def _run_record(spec: RunSpec) -> dict:
    return record_of(run(spec))


def _run_records_lockstep(specs: list[RunSpec]) -> list[dict]:
    """The records of a batch of runs stepped in lockstep (:func:`fuzzy_foaic.bench.batch.run_lockstep`)."""
    from .batch import run_lockstep

    return [record_of(r) for r in run_lockstep(specs)]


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
    check_plan(specs)
    return specs


# ----------------------------------------------------------------------------- faults


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived (see :func:`stop_on_signals`); ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.kept: tuple[Path | None, int, int] | None = None
        """Set by :func:`run_bench`: (result folder, finished runs, planned runs)."""


class BenchError(Exception):
    """The bench cannot go on (a worker died, the pool is misconfigured); ``status`` is the exit code."""

    status = 1


class WorkerLost(BenchError, BrokenProcessPool):
    """A worker process ended while it ran or was to run a task (killed, out of memory)."""


class SignalState:
    """What :func:`stop_on_signals` caught: the signals, in order."""

    def __init__(self) -> None:
        self.fired: list[int] = []


@contextlib.contextmanager
def stop_on_signals() -> Iterator[SignalState]:
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, once: later signals are
    ignored while the bench cleans up (the previous handlers come back on exit). Elsewhere than in
    the main thread it does nothing."""
    state = SignalState()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return

    def handler(signum, frame):
        state.fired.append(signum)
        if len(state.fired) == 1:
            raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield state
    finally:
        for s, h in old.items():
            signal.signal(s, h)


# ----------------------------------------------------------------------------- the worker pool

START_METHOD_ENV = "FUZZY_FOAIC_START_METHOD"
"""Environment variable naming the multiprocessing start method (``fork``, ``spawn``, ``forkserver``)."""
JOBS_PER_CORE = 4
"""``--jobs`` is at most this many worker processes per core."""
WATCHDOG_PERIOD_S = 0.5
"""How often a worker checks that the bench still runs [s] (where no parent-death signal exists)."""
_PR_SET_PDEATHSIG = 1
_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _guard_worker(parent_pid: int) -> None:
    """In a worker: die with the parent; leave SIGINT to the parent (which stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):  # blocked by the pool while it started the workers
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    ppid = os.getppid()
    if not _alive(parent_pid):
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid, ppid), name="parent-watchdog", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _watch_parent(parent_pid: int, ppid: int) -> None:
    while True:
        time.sleep(WATCHDOG_PERIOD_S)
        if os.getppid() != ppid or not _alive(parent_pid):
            os._exit(1)


def _worker_main(conn, parent_pid: int) -> None:
    """A worker: run the tasks the pool sends, one at a time, until it sends ``None``."""
    _guard_worker(parent_pid)
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            task = pickle.loads(data)
            if task is None:
                return
            fn, args, kwargs = task
            reply = (True, fn(*args, **kwargs), None)
        except BaseException as exc:  # the task's own error goes back to the caller's future
            reply = (False, exc, traceback.format_exc())
        try:
            blob = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:
            blob = pickle.dumps((False, RuntimeError(f"the result cannot be sent back: {exc!r}"), traceback.format_exc()))
        try:
            conn.send_bytes(blob)
        except OSError:
            return


class _RemoteTraceback(Exception):
    def __init__(self, tb: str) -> None:
        super().__init__(tb)
        self.tb = tb

    def __str__(self) -> str:
        return self.tb


class _Worker:
    __slots__ = ("process", "conn", "task")

    def __init__(self, process, conn) -> None:
        self.process = process
        self.conn = conn
        self.task: Future | None = None


class WorkerPool(Executor):
    """A process pool with the :class:`concurrent.futures.Executor` interface (``submit``, ``map``,
    ``shutdown``, ``with``) that can be stopped at once.

    Each worker gets one task at a time, so nothing is queued inside a worker: cancelling
    (``shutdown(cancel_futures=True)``) or :meth:`kill` leaves no run behind. Leaving a ``with``
    block on an exception (an interrupt) kills the workers instead of waiting for them. The
    workers are started together, at the first ``submit``, by the thread that calls it.
    """

    def __init__(self, max_workers: int, mp_context=None) -> None:
        if max_workers < 1:
            raise ValueError("max_workers must be >= 1")
        self._jobs = max_workers
        self._ctx = mp_context or multiprocessing.get_context()
        self._queue: collections.deque = collections.deque()
        self._lock = threading.RLock()
        self._wake_r, self._wake_w = multiprocessing.Pipe(duplex=False)
        self._workers: list[_Worker] = []
        self._thread: threading.Thread | None = None
        self._shutdown = False
        self._broken: BaseException | None = None

    # -- Executor interface
    def submit(self, fn, /, *args, **kwargs) -> Future:
        with self._lock:
            if self._broken is not None:
                raise WorkerLost(f"the pool is stopped: {self._broken}")
            if self._shutdown:
                raise RuntimeError("cannot submit to a pool that was shut down")
            fut: Future = Future()
            self._queue.append((fut, fn, args, kwargs))
            if self._thread is None:
                self._start()
        self._wake()
        return fut

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True
            if cancel_futures:
                while self._queue:
                    self._queue.popleft()[0].cancel()
        self._wake()
        if wait and self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.shutdown(wait=True)
        else:
            self.kill()
        return False

    # -- stopping at once
    def kill(self) -> None:
        """Cancel what is queued, kill the workers now (their tasks' futures get
        :class:`~concurrent.futures.CancelledError`), and wait for them to end (about a millisecond)."""
        with self._lock:
            self._shutdown = True
            if self._broken is None:
                self._broken = CancelledError("the pool was stopped")
            while self._queue:
                self._queue.popleft()[0].cancel()
            for w in self._workers:
                if w.task is not None and not w.task.done():
                    w.task.set_exception(CancelledError("the pool was stopped"))
                w.task = None
        for w in self._workers:
            if w.process.exitcode is None:
                w.process.kill()
        self._wake()
        for w in self._workers:
            w.process.join(timeout=2.0)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    @property
    def pids(self) -> list[int]:
        """The workers' process ids (empty before the first ``submit``)."""
        return [w.process.pid for w in self._workers]

    # -- inside
    def _wake(self) -> None:
        try:
            self._wake_w.send_bytes(b"")
        except OSError:
            pass

    def _start(self) -> None:
        parent = os.getpid()
        # a signal during the start waits until the worker has installed its own handlers
        masked = hasattr(signal, "pthread_sigmask")
        if masked:
            old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
        try:
            for _ in range(self._jobs):
                mine, theirs = self._ctx.Pipe(duplex=True)
                proc = self._ctx.Process(
                    target=_worker_main, args=(theirs, parent), name="fuzzy-foaic-worker", daemon=True
                )
                proc.start()
                theirs.close()
                self._workers.append(_Worker(proc, mine))
        finally:
            if masked:
                signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        self._thread = threading.Thread(target=self._dispatch, name="fuzzy-foaic-pool", daemon=True)
        self._thread.start()

    def _fail(self, exc: BaseException) -> None:
        """Every pending future fails with ``exc``; the workers are killed."""
        with self._lock:
            if self._broken is None:
                self._broken = exc
            for w in self._workers:
                if w.task is not None and not w.task.done():
                    w.task.set_exception(exc)
                w.task = None
            while self._queue:
                fut = self._queue.popleft()[0]
                if fut.set_running_or_notify_cancel():
                    fut.set_exception(exc)
        for w in self._workers:
            if w.process.exitcode is None:
                w.process.kill()

    def _complete(self, w: _Worker, ok: bool, value, tb: str | None) -> None:
        with self._lock:
            fut, w.task = w.task, None
            if fut is None or fut.done():
                return
            if ok:
                fut.set_result(value)
            else:
                if tb and isinstance(value, BaseException):
                    value.__cause__ = _RemoteTraceback(tb)
                fut.set_exception(value)

    def _dispatch(self) -> None:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)  # they go to the main thread
        try:
            self._loop()
        except BaseException as exc:  # a bug here must not leave futures waiting forever
            exc.__cause__ = _RemoteTraceback(traceback.format_exc())
            self._fail(exc)
        finally:
            self._stop_workers()

    def _loop(self) -> None:
        while True:
            sends = []
            with self._lock:
                if self._broken is not None:
                    return
                idle = [w for w in self._workers if w.task is None]
                while idle and self._queue:
                    fut, fn, args, kwargs = self._queue.popleft()
                    if fut.set_running_or_notify_cancel():
                        w = idle.pop()
                        w.task = fut
                        sends.append((w, (fn, args, kwargs)))
                busy = any(w.task is not None for w in self._workers)
                if self._shutdown and not self._queue and not busy:
                    return
            for w, task in sends:
                try:
                    blob = pickle.dumps(task, protocol=pickle.HIGHEST_PROTOCOL)
                except Exception as exc:  # an unpicklable task fails its future only
                    self._complete(w, False, exc, traceback.format_exc())
                    continue
                try:
                    w.conn.send_bytes(blob)
                except OSError:
                    pass  # the worker died: its sentinel says so below
            waitables = [self._wake_r]
            waitables += [w.conn for w in self._workers if w.task is not None]
            waitables += [w.process.sentinel for w in self._workers]
            ready = set(multiprocessing.connection.wait(waitables))
            if self._wake_r in ready:
                while self._wake_r.poll():
                    self._wake_r.recv_bytes()
            for w in self._workers:
                if w.task is not None and w.conn in ready:
                    try:
                        data = w.conn.recv_bytes()
                    except (EOFError, OSError):
                        continue  # died: the sentinel
                    try:
                        ok, value, tb = pickle.loads(data)
                    except Exception as exc:
                        ok, value, tb = False, exc, traceback.format_exc()
                    self._complete(w, ok, value, tb)
            for w in self._workers:
                if w.process.sentinel in ready:
                    w.process.join(timeout=1.0)
                    with self._lock:
                        stopping = self._broken is not None
                    if not stopping:
                        code = w.process.exitcode
                        how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
                        self._fail(WorkerLost(f"worker process {w.process.pid} ended unexpectedly ({how})"))
                    return

    def _stop_workers(self) -> None:
        for w in self._workers:
            if w.process.exitcode is None:
                try:
                    w.conn.send_bytes(pickle.dumps(None))
                except OSError:
                    pass
        deadline = time.monotonic() + 5.0
        for w in self._workers:
            w.process.join(timeout=max(0.0, deadline - time.monotonic()))
            if w.process.exitcode is None:
                w.process.kill()
                w.process.join(timeout=1.0)
            w.conn.close()


def _pool(jobs: int) -> WorkerPool:
    """``jobs`` worker processes (a :class:`WorkerPool`, used like a ``ProcessPoolExecutor``); forked
    where the platform can (the parent's imports are reused), or the start method named by
    ``FUZZY_FOAIC_START_METHOD``. Workers resolve strategies by name."""
    methods = multiprocessing.get_all_start_methods()
    method = os.environ.get(START_METHOD_ENV) or ("fork" if "fork" in methods else "spawn")
    if method not in methods:
        err = BenchError(f"{START_METHOD_ENV} = {method!r} is not allowed: choose one of {', '.join(methods)}")
        err.status = 2
        raise err
    return WorkerPool(jobs, mp_context=multiprocessing.get_context(method))


def default_jobs() -> int:
    """The cores this process may use."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def max_jobs() -> int:
    """The largest ``--jobs``: :data:`JOBS_PER_CORE` per core."""
    return JOBS_PER_CORE * default_jobs()


# ----------------------------------------------------------------------------- the bench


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
            raise OutputError(
                f"{where}: cannot write the results ({exc.strerror or exc}); the bench stopped after "
                f"{len(done)} of {self.planned} runs"
            ) from None
        self._last_end = time.monotonic()
        self._last_cost = self._last_end - now
        self._written = len(done)


def run_bench(
    specs: list[RunSpec],
    out_dir: Path | None,
    jobs: int,
    progress: bool = False,
    on_record: Callable[[dict], None] | None = None,
    command: list[str] | None = None,
    on_result: Callable[[int, RunResult], None] | None = None,
    engine: str = "run",
) -> list[dict]:
    """Run ``specs``; keep the result files in ``out_dir`` up to date; return the records in plan
    order. With ``on_result``, each run also keeps its traces and scene (for the recordings) and
    is handed over as ``(plan index, result)`` as soon as it finishes. ``engine = "batch"`` (not
    with ``on_result``) runs the plan in lockstep batches, one plant model each
    (:func:`lockstep_batches`): the same records but the wall-clock metrics (``docs/batch.md``).

    On an exception (an :class:`Interrupted` signal, a :class:`WorkerLost`, an error in a
    callback) the workers are killed, the files rewritten with the finished runs
    (``complete: false``, ``stopped_by``) and the exception goes on."""
    meta = environment_metadata()
    meta["command"] = command or sys.argv
    meta["planned_runs"] = len(specs)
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
    try:
        if engine == "batch" and on_result is None:
            batches = lockstep_batches(specs, jobs)
            if jobs <= 1 or len(batches) <= 1:
                for idx in batches:
                    for i, rec in zip(idx, _run_records_lockstep([specs[i] for i in idx])):
                        finished(i, rec)
            else:
                with _pool(min(jobs, len(batches))) as pool:
                    futures = {pool.submit(_run_records_lockstep, [specs[i] for i in idx]): idx for idx in batches}
                    for fut in as_completed(futures):
                        for i, rec in zip(futures[fut], fut.result()):
                            finished(i, rec)
        elif jobs <= 1 or len(specs) <= 1:
            for i, spec in enumerate(specs):
                finished(i, work(spec))
        else:
            with _pool(min(jobs, len(specs))) as pool:
                futures = {pool.submit(work, spec): i for i, spec in enumerate(specs)}
                for fut in as_completed(futures):
                    finished(futures[fut], fut.result())
    except BaseException as exc:
        stopped = exc.args[0] if isinstance(exc, Interrupted) else f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, OutputError):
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


def run_many(specs: list[RunSpec], jobs: int) -> list[RunResult]:
    """Run ``specs`` (in a pool when ``jobs > 1``); the results with their traces, in order."""
    if jobs <= 1 or len(specs) <= 1:
        return [run(spec) for spec in specs]
    with _pool(min(jobs, len(specs))) as pool:
        return list(pool.map(run, specs))


def _progress_bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)
