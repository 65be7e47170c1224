"""The command line's entry point (``fuzzy-foaic``, ``python -m fuzzy_foaic``).

SIGINT and SIGTERM are blocked while the CLI's modules load (MuJoCo, Pinocchio, numpy: about
half a second): a Ctrl-C then would land inside an extension module's initialisation (a
traceback, or an ``ImportError``) or be lost. :func:`fuzzy_foaic.cli.main` unblocks them once
its handlers are in place, and a signal that came meanwhile is handled there as any other
(``interrupted (SIGINT): ...``, status 130 / 143).
"""

from __future__ import annotations

import signal


def main() -> int:
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    from .cli import main as cli_main

    return cli_main()
