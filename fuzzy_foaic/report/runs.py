"""The report's runs: the profiles and sweeps it varies, and the pool that runs them all at once."""

from __future__ import annotations

from ..bench.records import RunResult, RunSpec
from ..bench.runner import run_many
from ..scenario import Scenario

PROFILES = ("constant", "slope", "sine")
ALPHAS = (1.9, 1.8, 1.7, 1.6, 1.5, 1.4, 1.3, 1.2, 1.1)
KP_SWEEP = (0.5, 1.0, 2.0, 4.0)
SIGMA_SWEEP = (0.25, 0.5, 1.0, 2.0)
BETA_SWEEP = (0.9, 0.7, 0.5, 0.3)


class Runs:
    """Collects run specs under keys, runs them all at once (in a pool), then serves results."""

    def __init__(self) -> None:
        self.specs: dict[tuple, RunSpec] = {}
        self.results: dict[tuple, RunResult] = {}

    def add(self, key: tuple, strategy: str, scenario: Scenario, label: str | None = None) -> None:
        self.specs[key] = RunSpec(label or strategy, strategy, scenario)

    def execute(self, jobs: int, on_result=None) -> None:
        """Run every spec (``on_result(result)`` after each, for the progress)."""
        keys = list(self.specs)
        for key, result in zip(keys, run_many([self.specs[k] for k in keys], jobs, on_result)):
            self.results[key] = result

    def __getitem__(self, key: tuple) -> RunResult:
        return self.results[key]
