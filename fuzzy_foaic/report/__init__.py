"""The reproduction report: reads runs, writes report/REPORT.md with its figures.

``build_report`` is loaded on first use, so the command line reads the report's sizes
(:mod:`.sizes`) without loading the sections.
"""

from __future__ import annotations


def __getattr__(name: str):
    if name == "build_report":
        from .build import build_report

        return build_report
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["build_report"]
