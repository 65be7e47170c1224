"""Reuse of the report's long stages: a study or tuning folder whose recorded inputs equal today's
is read back, not recomputed (``fuzzy-foaic report --fresh`` recomputes everything).

Each such folder of the report (``study-<name>/``, ``tuning/``) gets ``report-inputs.json`` once
its stage has finished: what decides its numbers, namely

- the study's fingerprint (the base scenario after ``extends`` and overrides, the design, the
  strategies, the table's columns) or the tuning's settings, sets and overrides;
- the code: :func:`~fuzzy_foaic.bench.results.source_digest`, a hash of every file of the
  package (its modules, models, the shipped scenarios and the lock), so an edit of the code or of
  a shipped scenario, committed or not, is a change.

The record is removed before a stage recomputes and written after it ends, so an interrupted
stage is never taken for a finished one. A reused study is read back through the study's own
``resume`` (which checks its table against the plan again); a reused tuning through its
``tuning.json``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..bench.results import write_atomic
from .sizes import READ_BACK, about

INPUTS_NAME = "report-inputs.json"


def inputs_record(rep, kind: str, **parts: Any) -> dict:
    """What decides a stage of the report ``rep``: ``parts`` (JSON-able) and the code's digest."""
    return {"kind": kind, **parts, "code_sha256": rep.code_sha256}


def reusable(folder: Path, inputs: dict, fresh: bool, needs: tuple[str, ...] = ()) -> bool:
    """True where ``folder`` holds a finished stage with exactly ``inputs`` (and the files ``needs``)."""
    if fresh:
        return False
    try:
        recorded = json.loads((folder / INPUTS_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return recorded == json.loads(json.dumps(inputs)) and all((folder / n).is_file() for n in needs)


def forget(folder: Path) -> None:
    """Drop the record before the stage recomputes (an interrupted stage is not reused)."""
    (folder / INPUTS_NAME).unlink(missing_ok=True)


def remember(folder: Path, inputs: dict) -> None:
    """Record the inputs of a stage that has finished."""
    write_atomic(folder / INPUTS_NAME, json.dumps(inputs, indent=2, sort_keys=True) + "\n")


def study_stage(rep, study, out: Path, jobs: int, expected_s: Callable[[int], float] | None = None):
    """Run ``study`` into ``out`` as one stage of the report, or read it back where its record
    matches; returns the study's ``(plan, table)`` either way. ``expected_s(runs)``: the seconds
    its runs are expected to take, said on the stage's line (:mod:`.sizes`)."""
    from ..study.execute import TABLE_NAME, make_plan, run_study

    plan = make_plan(study)
    inputs = inputs_record(rep, "study", fingerprint=plan.fingerprint)
    runs = len(plan.samples) * len(plan.strategies)
    reuse = reusable(out, inputs, rep.fresh, needs=(TABLE_NAME,))
    expected = READ_BACK if reuse else (about(expected_s(runs)) if expected_s else None)
    with rep.progress.stage(f"study {study.name}", runs, expected=expected) as stage:
        if not reuse:
            forget(out)
        plan, table = run_study(study, out, jobs=jobs, resume=reuse, on_rows=stage.callback())
        if reuse:
            stage.note = "reused" if not plan.ran else f"reused, {plan.ran} missing rows run"
        remember(out, inputs)
    return plan, table
