"""Cost of one 6-DOF control step against the bare cost of its physics, measured in one run.

Reports, for the PUMA 560 polishing scenario:

* the full control step (sensor, strategy, IK, computed torque, surface update,
  friction, physics substeps, logging): the loop of ``fuzzy_foaic.sim.run``;
* the bare physics of that step: its ``mj_step`` calls alone, on the same scene
  in contact;
* their ratio (target <= 2x) and the real-time factor (target >= 100x);
* with ``--bench``, the wall time of the whole default bench (``fuzzy-foaic bench``,
  every scenario of ``scenarios/`` with the six strategies) on ``--jobs`` workers
  (target <= 15 s on 2 cores).

Each figure is printed beside its target; ``--check`` exits 1 when one is missed
(see ``benchmarks/targets.py``). Not a test: only the ratios are meaningful across
machines.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import targets

from fuzzy_foaic.bench.loop import RunSpec, run
from fuzzy_foaic.control.strategies import build
from fuzzy_foaic.plants import make_plant
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent


def steady_contact_plant(scenario):
    """A plant in steady polishing contact (400 periods of IO-AIC), for timing bare physics."""
    plant = make_plant(scenario)
    strategy = build("io-aic", scenario.strategy)
    for _ in range(400):  # reach contact and start the stroke
        u = strategy.step(plant.observed_force(), scenario.desired_force(plant.time_s))
        plant.command(plant.reference_position + u)
        plant.advance()
    assert plant.data.ncon > 0, "not in contact"
    return plant


def bare_physics_us(plant, periods: int) -> float:
    """Microseconds of ``substeps`` mj_step calls per period, from the plant's state."""
    m, d = plant.model, plant.data
    n = plant.substeps
    start = time.perf_counter()
    for _ in range(periods):
        for _ in range(n):
            mujoco.mj_step(m, d)
    return (time.perf_counter() - start) / periods * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios/puma560-constant.toml"))
    parser.add_argument("--strategy", default="fuzzy-fo-aic")
    parser.add_argument("--bench", action="store_true", help="also time the whole default bench")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s] instead of the scenario's")
    parser.add_argument("--repeat", type=int, default=5, help="runs timed, interleaved with the bare physics (best of)")
    targets.add_arguments(parser, {"ratio": ("<=", 2.0), "rtf": (">=", 100.0), "bench_wall_s": ("<=", 15.0)})
    args = parser.parse_args()
    checks = targets.Checks("bench_loop", args)

    overrides = {}
    if args.duration is not None:
        overrides = {"timing.duration_s": args.duration, "timing.contact_stage_s": min(1.0, args.duration / 2)}
    scenario = load_scenario(args.scenario, overrides)
    plant = steady_contact_plant(scenario)
    full_us = bare_us = float("inf")
    for _ in range(max(1, args.repeat)):  # interleaved, best of each: the same machine conditions
        result = run(RunSpec(args.strategy, args.strategy, scenario))
        steps = len(result.traces["t"])
        full_us = min(full_us, result.metrics["wall_time_s"] / steps * 1e6)
        bare_us = min(bare_us, bare_physics_us(plant, steps))
    period_us = scenario.timing.period_s * 1e6
    print(f"6-DOF control step ({scenario.name}, {args.strategy}, {scenario.timing.substeps} physics substeps)")
    print(f"  full control step:       {full_us:8.1f} us")
    print(f"  bare physics (mj_step):  {bare_us:8.1f} us")
    checks.add("ratio", "6-DOF control step / its bare mj_step substeps", full_us / bare_us, "x")
    checks.add("rtf", "real-time factor of one 6-DOF run", period_us / full_us, "x")

    if args.bench:
        with tempfile.TemporaryDirectory() as out:
            cmd = [sys.executable, "-m", "fuzzy_foaic", "bench", "--jobs", str(args.jobs), "--out", out]
            start = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - start
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            raise SystemExit("the bench failed")
        runs = sum(1 for line in proc.stdout.splitlines() if line.startswith("| ") and not line.startswith("| strategy"))
        checks.add("bench_wall_s", f"whole default bench ({runs} runs, {args.jobs} workers) wall time", wall, "s")
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
