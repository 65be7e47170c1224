"""Speed of the fast fuzzy evaluator against scikit-fuzzy, measured in the same run.

Both evaluate the same random inputs; the script checks they agree, then prints
the per-call cost of each and the ratio (target: >= 3000x). Not a test: timing
depends on the machine, only the ratio is meaningful.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fuzzy_foaic.control.fuzzy import FastFuzzyRule, build_skfuzzy_system


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reference-calls", type=int, default=40, help="scikit-fuzzy calls to time")
    parser.add_argument("--fast-calls", type=int, default=50000, help="fast-evaluator calls to time")
    args = parser.parse_args()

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
    print(f"  max |difference| on the timed inputs: {worst:.2e}")
    print(f"  speed ratio: {t_ref / t_fast:,.0f}x (target >= 3000x)")


if __name__ == "__main__":
    main()
