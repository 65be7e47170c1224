"""The command line's entry point (``fuzzy-foaic``, ``python -m fuzzy_foaic``).

SIGINT and SIGTERM are blocked while the CLI's modules load (MuJoCo, Pinocchio, numpy: about
half a second): a Ctrl-C then would land inside an extension module's initialisation (a
traceback, or an ``ImportError``) or be lost. :func:`fuzzy_foaic.cli.main` unblocks them once
its handlers are in place, and a signal that came meanwhile is handled there as any other
(``interrupted (SIGINT): ...``, status 130 / 143). The interpreter's own start, before this
module runs (some 50 ms), is not covered: a signal then is Python's default KeyboardInterrupt.

Before NumPy loads, the BLAS/OpenMP threads of every process of the command are limited to its
share of the cores (:mod:`fuzzy_foaic._threads`; the workers inherit the environment).
"""

from __future__ import annotations

import signal

from ._threads import limit_before_numpy


def main() -> int:
    if hasattr(signal, "pthread_sigmask"):  # POSIX
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    limit_before_numpy()  # BLAS/OpenMP threads: the command's processes' share, before NumPy loads
    from .cli import main as cli_main

    return cli_main()
