"""The Python API: run scenarios, studies, tunings and evaluations from scripts and notebooks, results as arrays and tables.

``fuzzy_foaic.run("puma560-sine", MyController, duration_s=2.0)`` is one run; :func:`run_many`,
:func:`run_study`, :func:`run_tuning` and :func:`run_evaluation` the rest; :func:`load_scenario` loads
and changes a scenario. ``docs/python.md`` walks through them; the reference is built from these
docstrings (``make docs``).
"""

from ..control.registry import register
from .calls import load_scenario, run, run_evaluation, run_many, run_study, run_tuning
from .inputs import ApiError
from .results import TRACE_UNITS, EvaluationResult, RunResult, RunSet, StudyResult, TuningResult

__all__ = [
    "TRACE_UNITS",
    "ApiError",
    "EvaluationResult",
    "RunResult",
    "RunSet",
    "StudyResult",
    "TuningResult",
    "load_scenario",
    "register",
    "run",
    "run_evaluation",
    "run_many",
    "run_study",
    "run_tuning",
]
