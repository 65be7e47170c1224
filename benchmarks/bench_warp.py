"""The warp backend (MuJoCo Warp on a device) beside the mujoco backend: world-steps per second.

Reports, on this machine, for N PUMA 560 worlds on the flat wall (the six strategies in turn, each
world its own noise seed), the full control loop of the batched engine (the strategies, the
sensor, the checks, the inner loop, the physics):

* world-steps per second (physics steps x worlds / the loop's wall time, the worlds' set-up
  excluded) on the warp backend and on the mujoco backend, at N = 1 024, 4 096, 16 384 on a
  GPU (``--device cuda``) or N = 16, 64 on the CPU device;
* the set-up per world (the plant, the strategy, the device's share of the model);
* the projected wall time of the 10 000-sample study of all six strategies on the PUMA 560
  (``scenarios/studies/puma560-uncertainty.toml`` at 10 000 samples: its runs x physics steps), at
  the largest N's rate plus the set-up of every world: set-up + steps / rate.

The targets are for one GPU: >= 500 000 world-steps/s of the full loop at the largest N, and the
study under 10 minutes. On the CPU device they are printed beside the figures and missed: Warp's
CPU device runs each kernel launch from Python, one after the other (``docs/warp.md``); the GPU
figures are then unmeasured. ``--check`` exits 1 when a target is missed. Not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import targets

from fuzzy_foaic.bench.batch import Lockstep, check_backend
from fuzzy_foaic.bench.loop import RunSpec
from fuzzy_foaic.bench.runner import plan
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.study import load_study

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "scenarios" / "studies" / "puma560-uncertainty.toml"
STUDY_SAMPLES = 10_000
GPU_WORLDS = (1024, 4096, 16384)
CPU_WORLDS = (16, 64)


def worlds(n: int, periods: int) -> list[RunSpec]:
    """``n`` PUMA 560 worlds of ``periods`` control periods: the six strategies in turn, one noise seed each."""
    base = load_scenario(ROOT / "scenarios" / "puma560-sine.toml", {"sensor.noise_std_n": 0.05})
    period = base.timing.period_s
    sc = load_scenario(
        ROOT / "scenarios" / "puma560-sine.toml",
        {"sensor.noise_std_n": 0.05, "timing.duration_s": periods * period, "timing.contact_stage_s": 0.5 * periods * period},
    )
    six = plan([sc], None)
    return [dataclasses.replace(six[i % 6], scenario=dataclasses.replace(sc, seed=i)) for i in range(n)]


def measure(n: int, periods: int, backend: str) -> tuple[float, float]:
    """``(world-steps per second of the loop, set-up seconds per world)`` of ``n`` worlds."""
    specs = worlds(n, periods)
    t0 = time.perf_counter()
    batch = Lockstep(specs, traces=False, backend=backend)
    t1 = time.perf_counter()
    batch.run()
    t2 = time.perf_counter()
    sc = specs[0].scenario
    steps = n * (sc.timing.steps) * sc.timing.substeps
    return steps / (t2 - t1), (t1 - t0) / n


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", choices=("cpu", "cuda"), help="the Warp device (default: cuda where present)")
    parser.add_argument("--worlds", type=int, nargs="+", help="the N to measure (default: 1024 4096 16384 on a GPU, 16 64 on the CPU)")
    parser.add_argument("--periods", type=int, default=50, help="control periods per measured run (default 50)")
    targets.add_arguments(parser, {"world_steps": (">=", 500_000.0), "study_s": ("<=", 600.0)})
    args = parser.parse_args()
    backend = check_backend("warp" if args.device is None else f"warp:{args.device}")
    device = backend.partition(":")[2]
    sizes = args.worlds or (GPU_WORLDS if device == "cuda" else CPU_WORLDS)
    print(f"device: {device}; warm-up (kernel compile or cache load) ...", flush=True)
    measure(2, 3, backend)
    checks = targets.Checks("bench_warp", args)
    rate = setup = 0.0
    for n in sizes:
        rate, setup = measure(n, args.periods, backend)
        ref_rate, ref_setup = measure(n, args.periods, "mujoco")
        print(f"N = {n}: warp {rate:,.0f} world-steps/s (set-up {setup * 1e3:.1f} ms/world); "
              f"mujoco {ref_rate:,.0f} world-steps/s (set-up {ref_setup * 1e3:.1f} ms/world); "
              f"warp / mujoco {rate / ref_rate:.2f}", flush=True)  # fmt: skip
    study = load_study(STUDY)  # its timing and strategies, at 10 000 samples (not a power of 2: counted, not sampled)
    timing = study.scenario.timing
    runs = STUDY_SAMPLES * len(study.strategies)
    physics = runs * timing.steps * timing.substeps
    projected = runs * setup + physics / rate
    print(f"the {STUDY_SAMPLES}-sample six-strategy PUMA 560 study: {runs} runs, {physics:.3g} physics steps; "
          f"projected {projected:.0f} s on {device} ({runs * setup:.0f} s set-up, {physics / rate:.0f} s stepping)")  # fmt: skip
    checks.add("world_steps", f"warp world-steps/s at N = {sizes[-1]} ({device})", rate, "/s")
    checks.add("study_s", f"projected {STUDY_SAMPLES}-sample PUMA study ({device})", projected, "s")
    if device != "cuda":
        print("the targets are for one GPU: on the CPU device they are unmeasured (these are the CPU figures)")
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
