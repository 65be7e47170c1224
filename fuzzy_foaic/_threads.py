"""BLAS and OpenMP threads: one per process that simulates, set before NumPy loads.

A run's arithmetic is a chain of short vector operations, one control period after the other
(the Grunwald-Letnikov sum over ``gl_memory`` samples is its largest: two dot products of up to
100 000 numbers a period). OpenBLAS splits each such call over a thread team: with one team per
worker process on a machine of as many cores, the teams oversubscribe it (measured: a 60-s
GL-bound bench on 2 cores took 140 s, 2.5 s with one thread), and even a single process gains
nothing on a busy machine (measured about 3x slower with 2 threads than with 1). So every
process of a command (the parent, which simulates when it runs in-process, the pool's workers,
Ray's) gets its share of the cores for these libraries, at most one thread
(:data:`THREADS_PER_PROCESS`).

:func:`limit_before_numpy` sets the libraries' environment variables (a value the user set
is kept) and must run before NumPy is first imported (the CLI's entry point does); the
workers inherit it. :func:`limit_loaded` limits the libraries already loaded, with
``threadpoolctl`` where it is installed (for a bench started from Python, where NumPy came
first). Nothing here imports NumPy.
"""

from __future__ import annotations

import os

THREAD_VARIABLES = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
"""The variables the BLAS and OpenMP runtimes read when they load."""

THREADS_PER_PROCESS = 1
"""The most BLAS/OpenMP threads of a simulating process (module docstring)."""


def cores() -> int:
    """The cores this process may run on."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def share(jobs: int = 0) -> int:
    """The threads of one of ``jobs`` simulating processes (0: as many as cores): its share of
    the cores, at most :data:`THREADS_PER_PROCESS`, at least one."""
    jobs = jobs or cores()
    return max(1, min(THREADS_PER_PROCESS, cores() // max(1, jobs)))


def physics_threads(processes: int) -> int:
    """The threads of one process's MuJoCo batches (``mujoco.batch.Batch``, the batched engine's
    CPU physics) when ``processes`` processes simulate at once: its share of the cores, at least
    one, so that threads times processes never exceeds the cores (``--jobs 1``: every core for the
    one process; ``--jobs`` = the cores: one thread each). The numbers do not depend on it."""
    return max(1, cores() // max(1, processes))


def thread_environment(threads: int | None = None) -> dict[str, str]:
    """The variables to set for ``threads`` (default :func:`share`) threads: those the user has
    not set."""
    value = str(threads if threads is not None else share())
    return {name: value for name in THREAD_VARIABLES if not os.environ.get(name)}


def limit_before_numpy(threads: int | None = None) -> dict[str, str]:
    """Set :func:`thread_environment` in this process (its children inherit it); returns what was set."""
    env = thread_environment(threads)
    os.environ.update(env)
    return env


def limit_loaded(threads: int | None = None) -> bool:
    """Limit the BLAS/OpenMP libraries already loaded in this process to ``threads`` (default
    :func:`share`) with ``threadpoolctl``; ``False`` where it is not installed (then only
    :func:`limit_before_numpy` limits them)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return False
    threadpool_limits(limits=threads if threads is not None else share())
    return True
