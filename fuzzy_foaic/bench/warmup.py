"""Compile the engines' numba loops once, so that a fresh checkout's processes load them from numba's cache.

``make venv`` runs it after the install (``python -m fuzzy_foaic.bench.warmup``): under a second
of simulation on the 1-DOF, the PUMA 560's flat wall and a cylinder, each as a single run,
as a batch of two worlds that end at different times (the loops' argument types of a whole batch
and of a subset of it) and as a batch of one. Without it, every process of a fresh checkout would compile them on
first use (about 10 s each), the tests' two workers included; numba keeps what it compiled in
``__pycache__`` (or its user cache where that is not writable).
"""

from __future__ import annotations

import time

from ..scenario import load_scenario
from .batch import run_lockstep
from .lookup import resolve_scenario
from .loop import run
from .records import RunSpec

SCENARIOS = ("onedof-sine", "puma560-constant", "puma560-cylinder-constant")
"""The scenarios whose loops are compiled (a 1-DOF group, the arms' flat wall, a workpiece)."""


def warm() -> float:
    """Run each of :data:`SCENARIOS` briefly through both engines; returns the seconds it took."""
    start = time.perf_counter()
    for name in SCENARIOS:
        specs = [
            RunSpec(f"warm-{i}", "fuzzy-fo-aic", load_scenario(resolve_scenario(name), {"timing.duration_s": duration,
                                                                                          "timing.contact_stage_s": 0.3}))
            for i, duration in enumerate((0.8, 0.6))  # in contact by then (the friction's aim runs)
        ]  # fmt: skip
        run(specs[0])
        run_lockstep(specs, traces=False)
        run_lockstep(specs[:1], traces=False)  # a batch of one: its arrays' layouts are other types to numba
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"compiled the engines' loops ({warm():.1f} s)")
