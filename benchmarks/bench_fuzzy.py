"""Speed of the fast fuzzy evaluator against scikit-fuzzy, measured in the same run.

Both evaluate the same random inputs; the script prints the per-call cost of
each, the ratio (target: >= 3000x) and their largest disagreement on the timed
inputs (target: <= 1e-9). ``--check`` exits 1 when a target is missed (see
``benchmarks/targets.py``). Not a test: timing depends on the machine, only the
ratio is meaningful.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import targets

from fuzzy_foaic.control.fuzzy import FastFuzzyRule, build_skfuzzy_system


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reference-calls", type=int, default=40, help="scikit-fuzzy calls to time")
    parser.add_argument("--fast-calls", type=int, default=50000, help="fast-evaluator calls to time")
    targets.add_arguments(parser, {"speedup": (">=", 3000.0), "agreement": ("<=", 1e-9)})
    args = parser.parse_args()
    checks = targets.Checks("bench_fuzzy", args)

    rng = np.random.default_rng(0)
    pts = [(float(e), float(d)) for e, d in rng.uniform(-10.0, 10.0, size=(args.fast_calls, 2))]
    sim = build_skfuzzy_system()
    fast = FastFuzzyRule()

    t0 = time.perf_counter()
    worst = 0.0
    for e, de in pts[: args.reference_calls]:
        sim.input["e_f"] = e
        sim.input["de_f"] = de
        sim.compute()
        worst = max(worst, abs(sim.output["sigma"] - fast(e, de)))
    t_ref = (time.perf_counter() - t0) / args.reference_calls

    t0 = time.perf_counter()
    for e, de in pts:
        fast(e, de)
    t_fast = (time.perf_counter() - t0) / len(pts)

    print("fuzzy sigma* evaluation (Mamdani, centroid, 49 rules)")
    print(f"  scikit-fuzzy ControlSystemSimulation: {t_ref * 1e3:9.3f} ms/call ({args.reference_calls} calls)")
    print(f"  fast evaluator:                       {t_fast * 1e6:9.3f} us/call ({len(pts)} calls)")
    checks.add("speedup", "fast evaluator speed-up over scikit-fuzzy", t_ref / t_fast, "x")
    checks.add("agreement", "max |fast - scikit-fuzzy| on the timed inputs", worst)
    return checks.finish()

if __name__ == "__main__":
    raise SystemExit(main())
