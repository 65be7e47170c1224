"""Cost of one 6-DOF control step against the bare cost of its physics, measured in one run.

Reports, for the PUMA 560 polishing scenario:

* the full control step (sensor, strategy, IK, computed torque, surface and
  friction update, physics substeps, logging): the loop of ``fuzzy_foaic.bench.loop.run``;
* the bare physics of that step: its ``mj_step`` calls alone, replayed on the same
  trajectory (the run's torques, surface stiffness and friction settings written
  back before each period's call, untimed) so nothing but MuJoCo runs between them;
* their ratio (target <= 2x) and the real-time factor (target >= 100x);
* for the record, the same ``mj_step`` calls timed inside the loop (with the
  controller's Python in between they run on colder caches) and the rest of the step;
* with ``--parts``, where one period goes inside the loop: observation, strategy, IK,
  computed torque, friction and surface update, physics, traces and checks (each
  timer adds ~0.1 us);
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
import numpy as np
import targets

from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent


MODEL_INPUTS = ("geom_solref", "actuator_gear", "actuator_biasprm", "actuator_forcerange")
"""The model arrays a plant rewrites each period (surface stiffness, friction actuators)."""


class RecordedPhysics:
    """Wraps ``mujoco.mj_step`` during one run: times every call in the loop and records its
    inputs (``ctrl`` and :data:`MODEL_INPUTS`) and the state before the first call, to replay them."""

    def __init__(self) -> None:
        self.inputs: list[tuple] = []
        self.in_loop_s = 0.0
        self.start_state = None

    def __enter__(self):
        self._mj_step = mujoco.mj_step

        def step(m, d, nstep=1):
            if self.start_state is None:
                self.start_state = (m, d, _state(m, d))
            self.inputs.append((d.ctrl.copy(), *(getattr(m, name).copy() for name in MODEL_INPUTS), nstep))
            t = time.perf_counter()
            self._mj_step(m, d, nstep)
            self.in_loop_s += time.perf_counter() - t

        mujoco.mj_step = step
        return self

    def __exit__(self, *exc):
        mujoco.mj_step = self._mj_step

    def replay_us(self) -> float:
        """Microseconds per period of the recorded ``mj_step`` calls, replayed from the recorded
        start state with their recorded inputs (written before each call, outside the timing)."""
        return self.replay()[0]

    def replay(self) -> tuple[float, mujoco.MjData]:
        """:meth:`replay_us` and the replay's final data (the run's final state, bit for bit)."""
        m, d, state = self.start_state
        d2 = mujoco.MjData(m)
        mujoco.mj_setState(m, d2, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d2)
        total = 0.0
        for ctrl, *arrays, nstep in self.inputs:
            d2.ctrl[:] = ctrl
            for name, value in zip(MODEL_INPUTS, arrays):
                getattr(m, name)[:] = value
            t = time.perf_counter()
            mujoco.mj_step(m, d2, nstep)
            total += time.perf_counter() - t
        return total / len(self.inputs) * 1e6, d2


def _state(m, d):
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    return state


PARTS = (
    ("Episode", "observe", "observation (sensor, f_d, true force)"),
    ("strategy", "step", "strategy"),
    ("Plant", "command", "inner loop: IK + computed torque"),
    ("ArmPlant", "joint_reference", "  of which the IK (joint references)"),
    ("Plant", "advance", "advance: friction + surface update + physics"),
    ("mujoco", "mj_step", "  of which the physics (mj_step)"),
)
"""(owner, method, label) of the parts :func:`parts_us` times; indented labels are shares of the part above."""


def parts_us(spec: RunSpec) -> dict[str, float]:
    """Microseconds per period of each part of the loop, timed inside one run of :func:`run`
    (the parts' methods wrapped on their classes for that run)."""
    from fuzzy_foaic import plants
    from fuzzy_foaic.bench import construct, loop

    spent: dict[str, float] = {}
    patched = []

    def timed(owner, attr, key):
        original = getattr(owner, attr)

        def wrapper(*a, **k):
            t = time.perf_counter()
            out = original(*a, **k)
            spent[key] = spent.get(key, 0.0) + time.perf_counter() - t
            return out

        patched.append((owner, attr, original, attr in vars(owner)))
        setattr(owner, attr, wrapper)

    strategy_class = type(construct.build_strategy(spec.strategy, spec.scenario).strategy)
    owners = {"Episode": loop.Episode, "Plant": plants.Plant, "ArmPlant": plants.ArmPlant, "mujoco": mujoco}
    owners["strategy"] = strategy_class
    for owner, attr, key in PARTS:
        timed(owners[owner], attr, key)
    try:
        result = run(spec)
    finally:
        for owner, attr, original, own in reversed(patched):
            if own:
                setattr(owner, attr, original)
            else:
                delattr(owner, attr)
    total = result.metrics["wall_time_s"]
    periods = len(result.traces["t"]) - 1
    order = [key for _, _, key in PARTS if key in spent]  # the loop's order, parts before their shares
    out = {key: spent[key] / periods * 1e6 for key in order}
    top = sum(spent[key] for key in order if not key.startswith("  "))
    out["traces, checks and the loop itself"] = (total - top) / periods * 1e6
    out["total"] = total / periods * 1e6
    return out


def recorded_run(spec: RunSpec):
    """One run with its physics recorded (:class:`RecordedPhysics`); the run's model is kept."""
    with RecordedPhysics() as physics:
        result = run(spec)
    return result, physics


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios/puma560-constant.toml"))
    parser.add_argument("--strategy", default="fuzzy-fo-aic")
    parser.add_argument("--bench", action="store_true", help="also time the whole default bench")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s] instead of the scenario's")
    parser.add_argument("--repeat", type=int, default=5, help="runs timed, interleaved with the bare physics (best of)")
    parser.add_argument("--parts", action="store_true", help="also print where a period goes inside the loop")
    targets.add_arguments(parser, {"ratio": ("<=", 2.0), "rtf": (">=", 100.0), "bench_wall_s": ("<=", 15.0)})
    args = parser.parse_args()
    checks = targets.Checks("bench_loop", args)

    overrides = {}
    if args.duration is not None:
        overrides = {"timing.duration_s": args.duration, "timing.contact_stage_s": min(1.0, args.duration / 2)}
    scenario = load_scenario(args.scenario, overrides)
    spec = RunSpec(args.strategy, args.strategy, scenario)
    _, physics = recorded_run(spec)
    periods = len(physics.inputs)
    full_us = bare_us = in_loop_us = float("inf")
    for _ in range(max(1, args.repeat)):  # interleaved, best of each: the same machine conditions
        result = run(spec)
        full_us = min(full_us, result.metrics["wall_time_s"] / (len(result.traces["t"]) - 1) * 1e6)
        bare_us = min(bare_us, physics.replay_us())
        in_loop_us = min(in_loop_us, recorded_run(spec)[1].in_loop_s / periods * 1e6)
    period_us = scenario.timing.period_s * 1e6
    print(f"6-DOF control step ({scenario.name}, {args.strategy}, {scenario.timing.substeps} physics substeps)")
    print(f"  full control step:                   {full_us:8.1f} us")
    print(f"  bare physics (mj_step, replayed):    {bare_us:8.1f} us")
    print(f"  the same mj_step calls in the loop:  {in_loop_us:8.1f} us  (the rest of the step: "
          f"{full_us - in_loop_us:.1f} us)")
    if args.parts:
        print("  where a period goes inside the loop (one instrumented run):")
        for name, us in parts_us(spec).items():
            print(f"    {name:46s} {us:7.1f} us")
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
