"""The worker process pool: workers that die with the command and ignore SIGINT, a lost worker reported.

:class:`WorkerPool` has the :class:`concurrent.futures.Executor` interface. Its workers never
outlive the command: they die with it (Linux ``PR_SET_PDEATHSIG``, plus a watchdog thread on the
parent's pid everywhere) and ignore SIGINT (the command stops them); one that dies on its own
(killed, out of memory) fails the pool with :class:`~fuzzy_foaic.bench.faults.WorkerLost`.
"""

from __future__ import annotations

import collections
import ctypes
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import CancelledError, Executor, Future

from .._threads import limit_loaded
from .faults import BenchError, WorkerLost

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
    """Process ``pid`` runs: it exists and, where ``/proc`` tells, is not a zombie (a parent killed
    but not yet reaped by its own parent still answers ``kill(pid, 0)``)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return not _zombie(pid)


def _zombie(pid: int) -> bool:
    """``/proc/<pid>/stat`` gives the state ``Z`` (Linux; ``False`` where it cannot be read)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return False
    end = stat.rfind(b")")  # the state follows the command name, which may hold spaces and parentheses
    return stat[end + 2 : end + 3] == b"Z"


def _watch_parent(parent_pid: int, ppid: int) -> None:
    while True:
        time.sleep(WATCHDOG_PERIOD_S)
        if os.getppid() != ppid or not _alive(parent_pid):
            os._exit(1)


def _worker_main(conn, parent_pid: int) -> None:
    """A worker: run the tasks the pool sends, one at a time, until it sends ``None``. Its
    BLAS/OpenMP threads are its share of the cores (:mod:`fuzzy_foaic._threads`: the environment
    it inherited, and threadpoolctl where installed)."""
    _guard_worker(parent_pid)
    limit_loaded()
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


def worker_pool(jobs: int) -> WorkerPool:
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
