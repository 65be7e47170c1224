"""The batched engine (``fuzzy_foaic.bench.batch.run_lockstep``) against its physics and the per-run engine.

Reports, on this machine:

* per world and control period, at N = 1, 64, 256 PUMA 560 worlds (fuzzy-fo-aic, the flat
  wall and the cylinder): the full batched step, the bare physics of the same N worlds (their
  ``mj_step`` calls, recorded from their single runs, replayed from the recorded start states
  over one ``MjData`` per world in a Python loop, with the recorded inputs written before each
  period's calls, untimed, as ``bench_loop.py`` replays one run) and their ratio (targets: 4.0 at
  N = 1, 1.5 at N = 64, 1.3 at N = 256 on the flat wall, 1.5 on the cylinder);
* ``threads_speedup``: one batch of 256 flat-wall worlds, the whole engine with its MuJoCo batch
  on 2 threads against 1 (target >= 1.4);
* ``setup_ms_per_world``: building 1 024 PUMA worlds (target <= 1 ms a world);
* a ``--puma-runs``-run PUMA 560 study (1 002 runs: 167 samples x 6 strategies) on ``--jobs``
  workers with ``--engine run`` and ``--engine batch``, side by side (``study_speedup``), and
  ``study_overhead``: the batched study's wall time times its workers over the bare physics of its
  runs (the periods it stepped times the bare cost per world-period measured above at N = 256 on
  the flat wall; target <= 1.6);
* the peak memory of N = 1 024 PUMA worlds with metrics only, in a process of its own (the
  full run's tables allocated; ``--memory-periods`` periods stepped): target <= 1 GB;
* with ``--equal``: every default run (all 144 of ``make bench``) in lockstep, compared with its
  single run: traces, metrics and stop reasons equal, bit for bit (not a speed figure; a check).

Each figure is printed beside its target; ``--check`` exits 1 when one is missed (see
``benchmarks/targets.py``). Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import targets

from fuzzy_foaic.bench.batch import Lockstep
from fuzzy_foaic.bench.loop import expand_runs, run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
MODEL_INPUTS = ("geom_solref", "actuator_gear", "actuator_biasprm", "actuator_forcerange")
"""The model arrays a plant rewrites each period (surface stiffness, friction actuators)."""


def worlds(name: str, n: int, duration: float, strategy: str = "fuzzy-fo-aic") -> list[RunSpec]:
    """``n`` worlds of a shipped scenario, each with its own noise seed (0.05 N of sensor noise)."""
    overrides = {"timing.duration_s": duration, "timing.contact_stage_s": min(1.0, duration / 2), "sensor.noise_std_n": 0.05}
    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml", overrides)
    return [RunSpec(f"{strategy}-{i}", strategy, dataclasses.replace(sc, seed=i)) for i in range(n)]


class Recorder:
    """Wraps ``mujoco.mj_step`` during single runs: per world (its MjData) the start state and
    every call's inputs (``ctrl`` and :data:`MODEL_INPUTS`), to replay them. (The batched engine
    steps on MuJoCo's batch API; its worlds' single runs make the same calls with the same inputs,
    bit for bit.)"""

    def __enter__(self):
        self._step = mujoco.mj_step
        self.worlds: dict[int, list] = {}

        def step(m, d, nstep=1):
            record = self.worlds.get(id(d))
            if record is None:
                record = self.worlds[id(d)] = [m, _state(m, d), []]
            record[2].append((d.ctrl.copy(), *(getattr(m, a).copy() for a in MODEL_INPUTS), nstep))
            self._step(m, d, nstep)

        mujoco.mj_step = step
        return self

    def __exit__(self, *exc):
        mujoco.mj_step = self._step

    def replay_us(self) -> float:
        """Microseconds per world and period of the recorded calls: each period, every world's
        inputs written (untimed), then the N worlds' ``mj_step`` calls timed together."""
        runs = []
        for m, state, calls in self.worlds.values():
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
            mujoco.mj_forward(m, d)
            runs.append((m, d, calls))
        periods = max(len(c) for _, _, c in runs)
        total, count = 0.0, 0
        for k in range(periods):
            now = [(m, d, calls[k]) for m, d, calls in runs if k < len(calls)]
            for m, d, (ctrl, *arrays, _) in now:
                d.ctrl[:] = ctrl
                for name, value in zip(MODEL_INPUTS, arrays):
                    getattr(m, name)[:] = value
            start = time.perf_counter()
            for m, d, call in now:
                mujoco.mj_step(m, d, call[-1])
            total += time.perf_counter() - start
            count += len(now)
        return total / count * 1e6


def _state(m, d):
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    return state


def full_us(specs: list[RunSpec], threads: int = 1) -> float:
    """Microseconds per world and period of the batched run (set-up excluded)."""
    batch = Lockstep(specs, traces=False, threads=threads)
    start = time.perf_counter()
    results = batch.run()
    wall = time.perf_counter() - start
    periods = sum(len(r.traces["t"]) - 1 for r in results)
    return wall / periods * 1e6


RATIO_SIZES = (1, 64, 256)
"""The batch sizes whose ratio to the bare physics has a target."""


def step_figures(checks: targets.Checks, args) -> float:
    """The ratios to the bare physics; returns the bare cost per world-period [us] of the flat wall's
    largest batch (the study's reference)."""
    print(f"per world and period ({args.duration:g} s runs, fuzzy-fo-aic, best of {args.repeat}):")
    print(f"  {'scenario':<26} {'N':>5} {'full [us]':>10} {'bare [us]':>10} {'ratio':>7}")
    shapes = {"flat": "puma560-constant", "cylinder": "puma560-cylinder-constant"}
    reference = float("nan")
    for key in args.shapes:
        name = shapes[key]
        for n in args.sizes:
            specs = worlds(name, n, args.duration)
            with Recorder() as rec:
                for spec in specs:
                    run(spec)
            full = bare = float("inf")
            for _ in range(args.repeat):  # interleaved, best of each: the same machine conditions
                full = min(full, full_us(specs))
                bare = min(bare, rec.replay_us())
            print(f"  {name:<26} {n:>5} {full:>10.1f} {bare:>10.1f} {full / bare:>7.2f}")
            if n in RATIO_SIZES:
                checks.add(f"ratio_{key}_{n}", f"batched step / bare physics, {name}, N = {n}", full / bare, "x")
            if key == "flat":
                reference = bare
    return reference


def threads_figure(checks: targets.Checks, args) -> None:
    specs = worlds("puma560-constant", 256, min(args.duration, 1.0))
    one = two = float("inf")
    for _ in range(args.repeat):
        one = min(one, full_us(specs, threads=1))
        two = min(two, full_us(specs, threads=2))
    print(f"256 flat-wall worlds: {one:.1f} us per world-period on 1 thread, {two:.1f} on 2")
    checks.add("threads_speedup", "one batch of 256 worlds, 2 threads against 1", one / two, "x")


def setup_figure(checks: targets.Checks, args) -> None:
    specs = worlds("puma560-constant", 1024, 0.1)
    start = time.perf_counter()
    Lockstep(specs, traces=False)
    ms = (time.perf_counter() - start) / len(specs) * 1e3
    print(f"building 1 024 PUMA worlds: {ms:.2f} ms a world")
    checks.add("setup_ms_per_world", "building 1 024 PUMA worlds, per world", ms, "ms")


STUDY = """[scenario]
extends = "{base}"
name = "bench-batch"
[study]
samples = {samples}
seed = 0
sampler = "lhs"
[study.vary]
"surface.location_error_m" = {{ uniform = [-0.004, -0.001] }}
"surface.stiffness_n_per_m" = {{ loguniform = [2000.0, 8000.0] }}
"sensor.noise_std_n" = {{ uniform = [0.0, 0.2] }}
"plant.model_mass_scale" = {{ uniform = [0.7, 1.0] }}
"""


def study_figure(checks: targets.Checks, args, bare_us: float) -> None:
    from fuzzy_foaic.study import load_study, run_study

    samples = max(1, round(args.puma_runs / 6))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        path.write_text(STUDY.format(base=ROOT / "scenarios" / "puma560-constant.toml", samples=samples))
        study = load_study(path)
        walls, tables = {}, {}
        for engine in ("run", "batch"):
            out = Path(tmp) / engine
            out.mkdir()
            start = time.perf_counter()
            run_study(study, out, jobs=args.jobs, engine=engine)
            walls[engine] = time.perf_counter() - start
            tables[engine] = (out / "study.parquet").read_bytes()
        periods = _study_periods(out / "study.parquet", study.scenario.timing.steps)
    runs = samples * 6
    print(f"{runs}-run PUMA 560 study, {args.jobs} workers: --engine run {walls['run']:.1f} s, "
          f"--engine batch {walls['batch']:.1f} s; tables byte for byte equal: {tables['run'] == tables['batch']}")
    checks.add("study_speedup", f"{runs}-run PUMA study, --engine run / --engine batch wall time", walls["run"] / walls["batch"], "x")
    overhead = walls["batch"] * args.jobs / (periods * bare_us * 1e-6)
    print(f"  batched: {periods} world-periods, {walls['batch'] * args.jobs / periods * 1e6:.1f} us of a core each "
          f"against {bare_us:.1f} us of bare physics")
    checks.add("study_overhead", f"{runs}-run PUMA study, batched: wall time x workers / bare physics", overhead, "x")


def _study_periods(table: Path, steps: int) -> int:
    """The control periods of a study's runs, each counted at its full length ``steps`` (a failed
    run stops early: with failures the figure is an upper bound, and the overhead a lower one)."""
    import pyarrow.parquet as pq

    stable = pq.read_table(table, columns=["stable"]).column("stable").to_pylist()
    failed = sum(1 for s in stable if not s)
    if failed:
        print(f"  {failed} of {len(stable)} runs failed: the study's periods are an upper bound")
    return len(stable) * steps


MEMORY = """
import resource, sys, dataclasses
from fuzzy_foaic.bench.batch import Lockstep
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario
sc = load_scenario(sys.argv[1])
specs = [RunSpec(str(i), "fuzzy-fo-aic", dataclasses.replace(sc, seed=i)) for i in range(int(sys.argv[2]))]
Lockstep(specs, traces=False).run(max_periods=int(sys.argv[3]))
# the peak of this process's own memory (VmHWM): ru_maxrss is inherited across exec on Linux, so a
# child of a large parent would report the parent's size
status = open("/proc/self/status").read() if sys.platform.startswith("linux") else ""
hwm = [int(line.split()[1]) * 1024 for line in status.splitlines() if line.startswith("VmHWM:")]
print(hwm[0] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def memory_figure(checks: targets.Checks, args) -> None:
    scenario = ROOT / "scenarios" / "puma560-constant.toml"
    proc = subprocess.run(
        [sys.executable, "-c", MEMORY, str(scenario), "1024", str(args.memory_periods)], capture_output=True, text=True
    )
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        raise SystemExit("the memory measurement failed")
    peak = int(proc.stdout.split()[-1]) / 2**30
    print(f"1 024 PUMA worlds, metrics only: peak resident memory {peak:.2f} GB")
    checks.add("memory_gb", "peak memory of 1 024 PUMA worlds, metrics only", peak, "GB")


def equal_check(checks: targets.Checks) -> None:
    """Every default scenario's runs in lockstep against their single runs, bit for bit."""
    from fuzzy_foaic.bench.batch import run_lockstep

    sys.path.insert(0, str(ROOT / "tests"))
    from test_batch_engine import assert_same

    names = sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml"))
    by_period: dict[float, list[RunSpec]] = {}
    for name in names:
        for spec in expand_runs(load_scenario(ROOT / "scenarios" / f"{name}.toml")):
            by_period.setdefault(spec.scenario.timing.period_s, []).append(spec)
    count = 0
    for specs in by_period.values():
        for spec, result in zip(specs, run_lockstep(specs)):
            assert_same(run(spec), result)
            count += 1
    print(f"all {count} default runs: the batched engine's traces, metrics and stop reasons equal the per-run engine's")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",")], default=list(RATIO_SIZES))
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s] of the speed runs")
    parser.add_argument("--repeat", type=int, default=2, help="runs timed, interleaved with the bare physics (best of)")
    parser.add_argument("--shapes", type=lambda s: s.split(","), default=["flat", "cylinder"],
                        help="the workpieces of the speed runs: flat, cylinder (comma-separated)")  # fmt: skip
    parser.add_argument("--jobs", type=int, default=2, help="workers of the study comparison")
    parser.add_argument("--puma-runs", type=int, default=1002, help="runs of the PUMA study comparison")
    parser.add_argument("--memory-periods", type=int, default=25, help="periods stepped in the memory measurement")
    parser.add_argument("--skip", action="append", default=[], choices=("steps", "threads", "setup", "study", "memory"))
    parser.add_argument("--equal", action="store_true", help="also check all 144 default runs bit for bit")
    targets.add_arguments(
        parser,
        {
            "ratio_flat_1": ("<=", 4.0),
            "ratio_flat_64": ("<=", 1.5),
            "ratio_flat_256": ("<=", 1.3),
            "ratio_cylinder_1": ("<=", 4.0),
            "ratio_cylinder_64": ("<=", 1.5),
            "ratio_cylinder_256": ("<=", 1.5),
            "threads_speedup": (">=", 1.4),
            "setup_ms_per_world": ("<=", 1.0),
            "study_speedup": (">=", 3.0),
            "study_overhead": ("<=", 1.6),
            "memory_gb": ("<=", 1.0),
        },
    )
    args = parser.parse_args()
    checks = targets.Checks("bench_batch", args)
    bare_us = float("nan")
    if "steps" not in args.skip:
        bare_us = step_figures(checks, args)
    if "threads" not in args.skip:
        threads_figure(checks, args)
    if "setup" not in args.skip:
        setup_figure(checks, args)
    if "study" not in args.skip:
        study_figure(checks, args, bare_us)
    if "memory" not in args.skip:
        memory_figure(checks, args)
    if args.equal:
        equal_check(checks)
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
