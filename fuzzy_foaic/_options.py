"""Command-line option types shared by the CLI's commands (``bench``, ``report``, ``study``, ``tune``)."""

from __future__ import annotations

import argparse

from .bench.runner import max_jobs


def jobs_option(text: str) -> int:
    """``--jobs``: a whole number from 1 to :func:`~fuzzy_foaic.bench.runner.max_jobs`."""
    hi = max_jobs()
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= hi:
        raise argparse.ArgumentTypeError(
            f"{text!r} is out of range: allowed whole numbers in [1, {hi}] (at most 4 worker processes per core)"
        )
    return value


def folder_option(text: str) -> str:
    """``--out``: a folder path, not empty (an empty one would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected a folder path (use . for the current folder)")
    return text
