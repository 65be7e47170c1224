"""Studies: Monte Carlo robustness and Sobol sensitivity of the strategies over sampled scenarios,
paired across strategies, on a local process pool or a Ray cluster (``fuzzy-foaic study``)."""

import importlib

_WHERE = {
    "TABLE_NAME": "execute", "Plan": "execute", "make_plan": "execute", "run_study": "execute",
    "Distribution": "spec", "Study": "spec", "StudyParams": "spec", "load_study": "spec",
    "summarize": "summary", "write_summary": "summary",
}  # fmt: skip


def __getattr__(name: str):
    """The public names, imported on first use (the submodules load scipy and pyarrow)."""
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)

__all__ = [
    "TABLE_NAME",
    "Distribution",
    "Plan",
    "Study",
    "StudyParams",
    "load_study",
    "make_plan",
    "run_study",
    "summarize",
    "write_summary",
]
