"""Studies: Monte Carlo robustness and Sobol sensitivity of the strategies over sampled scenarios,
paired across strategies, on a local process pool or a Ray cluster (``fuzzy-foaic study``)."""

from .execute import TABLE_NAME, Plan, make_plan, run_study
from .spec import Distribution, Study, StudyParams, load_study
from .summary import summarize, write_summary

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
