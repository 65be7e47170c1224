"""Shared test settings.

No test depends on the machine's speed: every wait in a test (a subprocess, a future, a process
that should end) is bounded by :data:`SAFETY_S`, a safety net far beyond what the awaited thing
takes on an idle machine, never the check itself. A test fails on what happened, not on when.

Tests marked ``slow`` are the full-size variants of capabilities that the default run covers with
a smaller configuration; ``make test`` leaves them out, ``make test-all`` runs them too.
"""

from __future__ import annotations

SAFETY_S = 600.0
"""Seconds any single wait in a test may take before the test gives up (10x or more the idle time
of the slowest thing awaited: a whole reduced report takes about 50 s on an idle 2-core machine)."""


def one_error_line(err: str) -> str:
    """``err`` as the one ``error: ...`` line a refused command prints (no traceback); returned."""
    err = err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def cli(capsys, *args) -> tuple[int, str]:
    """The command line run in-process: its exit status and what it printed on stderr."""
    from fuzzy_foaic.cli import main

    code = main(list(args))
    return code, capsys.readouterr().err
