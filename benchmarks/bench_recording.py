"""Overhead of the Rerun recording against the same run unrecorded, measured in one run.

For each scenario, as ``fuzzy-foaic bench --rerun`` records it (all six
strategies in one recording), and for a single run (``--strategy``): the runs
alone (``sim.run``) and the runs with the scene captured plus the recording
written (``capture_scene`` + ``write_recording``), each the best of
``--repeat`` tries. Prints the overhead in % of the unrecorded wall time
(target <= 10 %). Not a test: only the ratio is meaningful.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fuzzy_foaic.viz.recording import write_recording
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.bench.loop import RunSpec, expand_runs, run

ROOT = Path(__file__).resolve().parent.parent


def best_of(n: int, fn) -> float:
    best = float("inf")
    for _ in range(n):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenarios", nargs="*", default=["onedof-sine", "puma560-sine"])
    parser.add_argument("--strategy", default="fuzzy-fo-aic")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print("recording overhead (run + scene capture + .rrd) against the same run unrecorded")
    with tempfile.TemporaryDirectory() as tmp:
        write_recording(Path(tmp) / "warm.rrd", [run(RunSpec("io-ic", "io-ic", load_scenario(ROOT / "scenarios/onedof-constant.toml", {"timing.duration_s": 1.1})), capture_scene=True)])  # imports
        for name in args.scenarios:
            sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
            path = Path(tmp) / f"{name}.rrd"
            for what, specs in (("6 strategies", expand_runs(sc)), (args.strategy, [RunSpec(args.strategy, args.strategy, sc)])):
                plain = best_of(args.repeat, lambda: [run(s) for s in specs])
                recorded = best_of(args.repeat, lambda: write_recording(path, [run(s, capture_scene=True) for s in specs]))
                overhead = 100.0 * (recorded - plain) / plain
                print(
                    f"  {name:<14} {what:<13} unrecorded {plain:6.3f} s  recorded {recorded:6.3f} s  "
                    f"overhead {overhead:5.1f} % (target <= 10 %)"
                )


if __name__ == "__main__":
    main()
