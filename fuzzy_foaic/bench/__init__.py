"""The bench layer: the simulation loop, the batched engine, metrics, the process pool and the result files."""

from .batch import Lockstep, run_lockstep
from .construct import build_strategy
from .loop import Episode, Observation, expand_runs, run
from .metrics import METRIC_NAMES, compute_metrics
from .records import RunResult, RunSpec
from .runner import default_jobs, default_scenarios, plan, resolve_scenario, run_bench, run_many

__all__ = [
    "METRIC_NAMES",
    "Episode",
    "Lockstep",
    "Observation",
    "RunResult",
    "RunSpec",
    "build_strategy",
    "compute_metrics",
    "default_jobs",
    "default_scenarios",
    "expand_runs",
    "plan",
    "resolve_scenario",
    "run",
    "run_bench",
    "run_lockstep",
    "run_many",
]
