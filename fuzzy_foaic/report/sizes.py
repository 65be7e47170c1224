"""The report's three sizes (full, quick, reduced), their command-line options, and what each stage
is expected to take at each size, from one table of measured costs.

- ``full`` (``make report``): base samples 256 (1-DOF) and 256 (PUMA 560), 512 independent samples
  each, the scenario files' runs (5 s, contact stage 1 s);
- ``quick`` (``make report-quick``, ``fuzzy-foaic report --quick``): base samples 32 and 16 (64 and 32
  independent samples), the same runs;
- ``reduced`` (``fuzzy-foaic report --reduced``): base samples 2 and 2, short runs.

Short runs are 1.5 s with a contact stage of 0.5 s: a smoke test of the pipeline, the one the
test suite runs.

The expected times (:func:`expected_s`) come from :data:`COSTS`, measured on an idle 2-core
machine with the current engine: seconds per run per worker process for each study's plant, and
the other stages' typical seconds. Worker processes beyond the machine's cores add no speed.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class ReportSize:
    """One size of the report: the base samples of its two paper-choices studies (Saltelli) and
    whether its runs are short."""

    name: str
    command: str
    """How to make a report of this size."""
    onedof_samples: int
    """Base sample N of ``onedof-paper-choices`` (N (D + 2) rows a strategy, 2 N independent)."""
    puma_samples: int
    """... of ``puma560-paper-choices``."""
    short_runs: bool
    """1.5 s runs with a 0.5 s contact stage instead of the scenario files' (a smoke test)."""

    def __post_init__(self) -> None:
        if self.onedof_samples < 1 or self.puma_samples < 1:
            raise ValueError(f"{self.name}: base samples must be at least 1, got {self.onedof_samples}, {self.puma_samples}")


SIZES = {
    "full": ReportSize("full", "make report", 256, 256, False),
    "quick": ReportSize("quick", "make report-quick", 32, 16, False),
    "reduced": ReportSize("reduced", "fuzzy-foaic report --reduced", 2, 2, True),
}
"""The report's sizes by name; ``full`` is the default."""
FULL = SIZES["full"]
SHORT_RUNS = {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5}
"""The overrides of a size with short runs."""


def size_named(name: str) -> ReportSize:
    """The size called ``name``; a one-line error naming the allowed ones otherwise."""
    try:
        return SIZES[name]
    except KeyError:
        raise ValueError(f"report size {name!r}: allowed: {', '.join(SIZES)}") from None


def size_note(size: ReportSize) -> str:
    """What the report says of its size where it is not the full one (empty for the full)."""
    if size == FULL:
        return ""
    runs = (
        f"short runs ({SHORT_RUNS['timing.duration_s']:g} s, contact stage {SHORT_RUNS['timing.contact_stage_s']:g} s), "
        "a smoke test of the pipeline whose numbers are not the paper's conditions"
        if size.short_runs
        else "the scenario files' runs"
    )
    return (
        f"**{size.name.capitalize()} report** (`{size.command}`): its sizes are reduced: the paper-choices studies "
        f"at base samples {size.onedof_samples} (1-DOF) and {size.puma_samples} (PUMA 560), "
        f"{2 * size.onedof_samples} and {2 * size.puma_samples} independent samples; {runs}. The full report "
        f"(`{FULL.command}`) uses base samples {FULL.onedof_samples} and {FULL.puma_samples} "
        f"({2 * FULL.onedof_samples} and {2 * FULL.puma_samples} independent samples) of the paper's runs."
    )


def add_size_options(parser: argparse.ArgumentParser) -> None:
    """``--quick`` and ``--reduced`` (exclusive: the parser refuses both in one line) into ``size``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--quick", dest="size", action="store_const", const="quick", default="full",
        help=f"a quick look: the paper-choices studies at base samples {SIZES['quick'].onedof_samples} and {SIZES['quick'].puma_samples} "
        f"(default: the full report, {FULL.onedof_samples} and {FULL.puma_samples})",
    )  # fmt: skip
    group.add_argument(
        "--reduced", dest="size", action="store_const", const="reduced",
        help="short runs and 2 base samples: a smoke test of the pipeline",
    )  # fmt: skip


@dataclass(frozen=True)
class StageCosts:
    """Measured costs of the report's stages at one run length, on an idle 2-core machine."""

    onedof_run_s: float
    """A 1-DOF study run, seconds per run per worker process."""
    puma_run_s: float
    """A PUMA 560 study run, seconds per run per worker process."""
    runs_s: float
    """The runs of the figures and sweeps (2 worker processes)."""
    figures_s: float
    """The figures and tables of those runs."""
    stability_s: float
    """The stability boundary of sigma."""
    tuning_s: float
    """The tuning of the six built-ins (2 worker processes)."""

    def study_run_s(self, plant: str) -> float:
        """Seconds per run per worker process of the study on ``plant`` (``onedof``, ``puma560``)."""
        if plant not in ("onedof", "puma560"):
            raise ValueError(f"plant {plant!r}: allowed: onedof, puma560")
        return self.onedof_run_s if plant == "onedof" else self.puma_run_s


COSTS = {
    False: StageCosts(onedof_run_s=0.029, puma_run_s=0.063, runs_s=4.0, figures_s=7.0, stability_s=3.0, tuning_s=40.0),
    True: StageCosts(onedof_run_s=0.06, puma_run_s=0.10, runs_s=3.0, figures_s=7.0, stability_s=3.0, tuning_s=13.0),
}
"""Measured costs by ``short_runs``, on a 2-core machine with ``--jobs 2`` and the batched engine.
The paper's runs, in a whole ``make report`` from a clean clone on the idle machine (1 147 s in
all): the 1-DOF study 359 s for 24 576 runs, 0.029 s a run per worker process, and the PUMA 560
study 721 s for 23 040 runs, 0.063 s; the runs of the figures 4 s, their figures 7 s, the
stability boundary 3 s, the tuning 40 s. (``make report-quick`` on the same machine, 151 s in
all: 0.029 and 0.067 s a study run.) The short runs: a whole ``fuzzy-foaic report --reduced``
(47 s) on the same machine with other jobs running, where a study's own start-up is most of its
few seconds."""


MEASURED_PROCESSES = 2
"""The worker processes the stage seconds of :data:`COSTS` were measured with (``--jobs 2``)."""
READ_BACK = "a few seconds (finished before: read back)"
"""What a stage that is reused (:mod:`.stage_reuse`) is expected to take."""


def workers(jobs: int, cores: int | None = None) -> int:
    """Worker processes that run at once: ``jobs``, at most the machine's ``cores`` (default: its count)."""
    return max(1, min(jobs, cores or os.cpu_count() or 1))


def expected_s(runs: int, run_s: float, processes: int) -> float:
    """Expected seconds of ``runs`` runs at ``run_s`` seconds a run per worker process, on ``processes``."""
    if runs < 0 or run_s < 0 or processes < 1:
        raise ValueError(f"runs = {runs}, run_s = {run_s}, processes = {processes}: allowed runs, run_s >= 0, processes >= 1")
    return runs * run_s / processes


def about(seconds: float) -> str:
    """A duration as a reader waits for it: ``about 40 s`` under 90 s, else ``about 9 min``."""
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"seconds = {seconds}: allowed a finite value >= 0")
    if seconds < 90:
        return f"about {max(1, round(seconds))} s"
    return f"about {round(seconds / 60)} min"


def study_s(costs: StageCosts, plant: str, runs: int, jobs: int, cores: int | None = None) -> float:
    """Expected seconds of a study of ``runs`` runs on ``plant`` with ``jobs`` worker processes."""
    return expected_s(runs, costs.study_run_s(plant), workers(jobs, cores))


def stage_s(seconds: float, jobs: int, cores: int | None = None) -> float:
    """Expected seconds of a stage measured at :data:`MEASURED_PROCESSES` (``seconds``), on ``jobs``."""
    return expected_s(1, seconds * MEASURED_PROCESSES, workers(jobs, cores))


def total_s(costs: StageCosts, study_runs: dict[str, int], jobs: int, cores: int | None = None) -> float:
    """Expected seconds of a whole report: the studies of ``study_runs`` (plant -> runs) and the other
    stages of ``costs``, nothing reused."""
    others = costs.runs_s + costs.tuning_s
    return (
        sum(study_s(costs, plant, runs, jobs, cores) for plant, runs in study_runs.items())
        + stage_s(others, jobs, cores) + costs.figures_s + costs.stability_s
    )

