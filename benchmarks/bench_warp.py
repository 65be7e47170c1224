"""The warp backend (MuJoCo Warp on a device) beside the mujoco backend: world-steps per second.

Reports, on this machine, for N PUMA 560 worlds on the flat wall (the six strategies in turn, each
world its own noise seed), the full control loop of the batched engine (the strategies, the
sensor, the checks, the inner loop, the physics):

* world-steps per second (the periods whose physics the worlds stepped x substeps, a world that
  stops early counted to its stop, / the loop's wall time, the worlds' set-up excluded) on the warp
  backend and on the mujoco backend, at N = 1 024, 4 096, 16 384 on a GPU (``--device cuda``) or
  N = 16, 64 on the CPU device, with the share of the worlds that ran to their end in contact;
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
from typing import NamedTuple

import targets

from fuzzy_foaic.bench.batch import Lockstep, check_backend
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.bench.runner import plan
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.study import load_study

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "scenarios" / "studies" / "puma560-uncertainty.toml"
STUDY_SAMPLES = 10_000
GPU_WORLDS = (1024, 4096, 16384)
CPU_WORLDS = (16, 64)
DEFAULT_PERIODS = 100
"""Long enough for every world to touch the surface and run to its end in contact (at 50 periods
four of the six strategies have not touched it and stop at period 27: mostly contact-free physics)."""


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


class Measured(NamedTuple):
    rate: float
    """World-steps per second of the loop: the periods whose physics the worlds stepped x substeps / its wall time."""
    setup_s: float
    """Set-up seconds per world."""
    periods: int
    """The control periods stepped, all worlds together (a world that stops early steps no more): ``n x
    timing.steps`` when every world runs to its end."""
    in_contact: float
    """The share of the worlds that ran to their end in contact (touched the surface, never stopped)."""


def stepped_periods(results) -> int:
    """The control periods whose physics the worlds of ``results`` stepped: each world's recorded
    periods but its last (after which it stopped or ended)."""
    return sum(max(0, len(r.traces["t"]) - 1) for r in results)


def measure(n: int, periods: int, backend: str) -> Measured:
    """The loop's rate, set-up, periods stepped and share in contact of ``n`` worlds of ``periods`` periods."""
    specs = worlds(n, periods)
    t0 = time.perf_counter()
    batch = Lockstep(specs, traces=False, backend=backend)
    t1 = time.perf_counter()
    results = batch.run()
    t2 = time.perf_counter()
    stepped = stepped_periods(results)
    touching = sum(r.stop_reason is None and r.metrics["contact_time_s"] is not None for r in results)
    return Measured(stepped * specs[0].scenario.timing.substeps / (t2 - t1), (t1 - t0) / n, stepped, touching / n)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", choices=("cpu", "cuda"), help="the Warp device (default: cuda where present)")
    parser.add_argument("--worlds", type=int, nargs="+", help="the N to measure (default: 1024 4096 16384 on a GPU, 16 64 on the CPU)")
    parser.add_argument("--periods", type=int, default=DEFAULT_PERIODS,
                        help=f"control periods per measured run (default {DEFAULT_PERIODS}: every world to its end in contact)")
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
        dev = measure(n, args.periods, backend)
        ref = measure(n, args.periods, "mujoco")
        rate, setup = dev.rate, dev.setup_s
        print(f"N = {n}: warp {rate:,.0f} world-steps/s (set-up {setup * 1e3:.1f} ms/world; {dev.periods} of "
              f"{n * args.periods} world-periods stepped, {dev.in_contact:.0%} of the worlds to the end in contact); "
              f"mujoco {ref.rate:,.0f} world-steps/s (set-up {ref.setup_s * 1e3:.1f} ms/world); "
              f"warp / mujoco {rate / ref.rate:.2f}", flush=True)  # fmt: skip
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
