"""What stops a bench: SIGINT and SIGTERM as :class:`Interrupted`, a lost worker as :class:`WorkerLost`."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path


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


class _Hold:
    """How deep :func:`signals_held` blocks are nested, and the signal that came meanwhile."""

    depth = 0
    deferred: list[int] = []


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """The :class:`Interrupted` of a SIGINT or SIGTERM that comes while the block runs is raised
    when it ends (for the few lines that create, rename or remove a temporary file). Done in
    Python, not with the signal mask: a process-directed signal that one thread blocks is taken
    by another, and Python runs its handler in the main thread all the same."""
    _Hold.depth += 1
    try:
        yield
    finally:
        _Hold.depth -= 1
        if _Hold.depth == 0 and _Hold.deferred:
            raise Interrupted(_Hold.deferred.pop())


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
            if _Hold.depth:  # inside signals_held: raised when it ends
                _Hold.deferred.append(signum)
                return
            raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield state
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _Hold.deferred.clear()
