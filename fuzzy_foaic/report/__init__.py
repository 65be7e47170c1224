"""The reproduction report: reads runs, writes report/REPORT.md with its figures."""

from .build import build_report

__all__ = ["build_report"]
