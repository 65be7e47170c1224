"""Overhead of the Rerun recording against the same runs unrecorded, measured in one run.

For each scenario, as ``fuzzy-foaic bench --rerun`` records it (all six
strategies in one recording), and for a single run (``--strategy``): the runs
alone (``bench.loop.run``), the runs with the scene captured (``capture_scene``)
and the recording written from them (``write_recording``), each the best of
``--repeat`` tries taken in turn, in CPU time of the process (every thread). The
figure is the overhead, (captured - alone + recording) in % of the runs alone
(target <= 10 %). The breakdown beside it splits that overhead into

* capture: the loop copying the body poses and the contact point each period;
* file: ``write_recording`` of the same runs cut to their first period (the
  fixed cost of a file: stream, blueprint, static geometry, one chunk per entity);
* series: the rest of ``write_recording`` (the columns of every period).

``--check`` exits 1 when a target is missed (see ``benchmarks/targets.py``).
Not a test: only the ratio is meaningful.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import targets

from fuzzy_foaic.bench.loop import expand_runs, run
from fuzzy_foaic.bench.records import RunResult, RunSpec
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.viz.recording import write_recording

ROOT = Path(__file__).resolve().parent.parent


def timed(fn) -> float:
    """CPU time [s] of this process (every thread: Rerun encodes and writes in its own) while
    ``fn`` runs: less disturbed than wall time by other work on a shared machine."""
    start = time.process_time()
    fn()
    return time.process_time() - start


def first_period(result: RunResult) -> RunResult:
    """``result`` cut to its first period (the per-file cost without the per-period columns)."""
    scene = None
    if result.scene is not None:
        scene = {k: (v[:1] if k != "normal" else v) for k, v in result.scene.items()}
    return dataclasses.replace(result, traces={k: v[:1] for k, v in result.traces.items()}, scene=scene)


def measure(specs: list[RunSpec], path: Path, repeat: int) -> dict[str, float]:
    """Wall times [s], each the best of ``repeat`` tries taken in turn (so that a burst of
    load on the machine hits every variant alike): plain runs, captured runs, the recording
    alone and its per-file part."""
    results = [run(s, capture_scene=True) for s in specs]
    cut = [first_period(r) for r in results]
    variants = {
        "plain": lambda: [run(s) for s in specs],
        "captured": lambda: [run(s, capture_scene=True) for s in specs],
        "write": lambda: write_recording(path, results),
        "file": lambda: write_recording(path, cut),
    }
    best = dict.fromkeys(variants, float("inf"))
    for _ in range(repeat):
        for name, fn in variants.items():
            best[name] = min(best[name], timed(fn))
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", nargs="*", default=["onedof-sine", "puma560-sine"])
    parser.add_argument("--strategy", default="fuzzy-fo-aic")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s] instead of the scenarios'")
    targets.add_arguments(parser, {"overhead": ("<=", 10.0)})
    args = parser.parse_args()
    checks = targets.Checks("bench_recording", args)
    overrides = {}
    if args.duration is not None:
        overrides = {"timing.duration_s": args.duration, "timing.contact_stage_s": min(1.0, args.duration / 2)}

    print("recording overhead (run + scene capture + .rrd) against the same runs unrecorded")
    print("  scenario        runs          unrecorded  recorded  overhead = capture + file + series")
    with tempfile.TemporaryDirectory() as tmp:
        warm = load_scenario(ROOT / "scenarios/onedof-constant.toml", {"timing.duration_s": 1.1})
        write_recording(Path(tmp) / "warm.rrd", [run(RunSpec("io-ic", "io-ic", warm), capture_scene=True)])  # imports
        for name in args.scenarios:
            sc = load_scenario(ROOT / "scenarios" / f"{name}.toml", overrides)
            write_recording(Path(tmp) / "geometry.rrd", [run(RunSpec("io-ic", "io-ic", sc), capture_scene=True)])  # static geometry, built once per process
            for what, specs in (("6 strategies", expand_runs(sc)), (args.strategy, [RunSpec(args.strategy, args.strategy, sc)])):
                m = measure(specs, Path(tmp) / f"{name}.rrd", args.repeat)
                pct = {k: 100.0 * v / m["plain"] for k, v in m.items()}
                capture = pct["captured"] - 100.0
                overhead = capture + pct["write"]
                recorded = m["captured"] + m["write"]
                print(
                    f"  {name:<15} {what:<13} {m['plain']:8.3f} s {recorded:8.3f} s  {overhead:5.1f} % = "
                    f"{capture:4.1f} + {pct['file']:4.1f} + {pct['write'] - pct['file']:4.1f} %  "
                    f"(file {m['file'] * 1e3:.1f} ms)"
                )
                checks.add("overhead", f"recording overhead, {name}, {what}", overhead, "%")
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
