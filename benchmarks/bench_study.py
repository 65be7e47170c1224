"""Throughput of a study (``fuzzy-foaic study``) on the local process pool and on Ray.

Reports, on this machine:

* the single-process rate (runs/s) of the 1-DOF study's rows, run one after the other in
  this process (the first ``--single-rows`` rows);
* the local pool's rate on the whole study (``--samples`` x 6 strategies, ``--jobs`` workers)
  over the single-process rate times the workers (target >= 0.85);
* Ray's rate on the same study (a local Ray instance with ``--jobs`` CPUs, its ~3 s start-up
  left out and printed apart) over the local pool's (target >= 0.85);
* the wall time of a ``--puma-runs``-run PUMA 560 study on ``--jobs`` workers (target <= 160 s
  on 2 cores: 1 000 runs of ~0.25 s each over 2 workers at 80 % efficiency).

Each figure is printed beside its target; ``--check`` exits 1 when one is missed (see
``benchmarks/targets.py``). Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import targets

from fuzzy_foaic.study import load_study, make_plan, run_study
from fuzzy_foaic.study.execute import run_row

ROOT = Path(__file__).resolve().parent.parent

VARY = """
[study.vary]
"surface.location_error_m" = { uniform = [-0.004, -0.001] }
"surface.stiffness_n_per_m" = { loguniform = [2000.0, 8000.0] }
"sensor.noise_std_n" = { uniform = [0.0, 0.2] }
"plant.model_mass_scale" = { uniform = [0.7, 1.0] }
"""


def study_file(folder: Path, base: str, name: str, samples: int, sampler: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(
        f'[scenario]\nextends = "{ROOT / "scenarios" / base}"\nname = "{name}"\n'
        f'[study]\nsamples = {samples}\nseed = 0\nsampler = "{sampler}"\n{VARY}'
    )
    return path


def timed_study(study, folder: Path, **kwargs) -> tuple[float, int]:
    start = time.perf_counter()
    plan, table = run_study(study, folder, **kwargs)
    return time.perf_counter() - start, table.num_rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=256, help="samples of the 1-DOF study (6 strategies each)")
    parser.add_argument("--single-rows", type=int, default=60, help="rows timed in a single process")
    parser.add_argument("--jobs", type=int, default=2, help="workers of the pool and CPUs of Ray")
    parser.add_argument("--puma-runs", type=int, default=1000, help="runs of the PUMA study (0: skip)")
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray figure")
    targets.add_arguments(
        parser, {"pool_efficiency": (">=", 0.85), "ray_vs_pool": (">=", 0.85), "puma_wall_s": ("<=", 160.0)}
    )
    args = parser.parse_args()
    checks = targets.Checks("bench_study", args)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sampler = "sobol" if args.samples & (args.samples - 1) == 0 else "lhs"
        study = load_study(study_file(tmp, "onedof-constant.toml", "bench-onedof", args.samples, sampler))
        plan = make_plan(study)
        rows = plan.rows()[: args.single_rows]
        start = time.perf_counter()
        for r in rows:
            run_row(r)
        single = len(rows) / (time.perf_counter() - start)
        print(f"1-DOF study: {len(plan.samples)} samples x {len(plan.strategies)} strategies")
        print(f"  single process: {single:7.2f} runs/s ({len(rows)} rows)")

        (tmp / "pool").mkdir()
        wall, n = timed_study(study, tmp / "pool", executor="local", jobs=args.jobs)
        pool = n / wall
        print(f"  local pool:     {pool:7.2f} runs/s ({n} rows, {args.jobs} workers, {wall:.1f} s)")
        checks.add("pool_efficiency", f"local pool / ({args.jobs} x single process)", pool / (args.jobs * single))

        if not args.no_ray:
            try:
                import ray
            except ImportError:
                print("  ray: not installed (pip install 'fuzzy_foaic[ray]')", file=sys.stderr)
                checks.add("ray_vs_pool", "Ray / local pool (Ray not installed)", math.nan)
            else:
                start = time.perf_counter()
                ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False)
                startup = time.perf_counter() - start
                try:
                    (tmp / "ray").mkdir()
                    wall, n = timed_study(study, tmp / "ray", executor="ray", jobs=args.jobs)
                finally:
                    ray.shutdown()
                on_ray = n / wall
                print(f"  ray:            {on_ray:7.2f} runs/s ({n} rows, {wall:.1f} s; start-up {startup:.1f} s apart)")
                same = (tmp / "ray" / "study.parquet").read_bytes() == (tmp / "pool" / "study.parquet").read_bytes()
                print(f"  ray table == local table: {same}")
                checks.add("ray_vs_pool", "Ray / local pool (same study, same machine)", on_ray / pool)

        if args.puma_runs:
            per = math.ceil(args.puma_runs / 6)
            puma = load_study(study_file(tmp, "puma560-constant.toml", "bench-puma", per, "lhs"))
            (tmp / "puma").mkdir()
            wall, n = timed_study(puma, tmp / "puma", executor="local", jobs=args.jobs)
            print(f"PUMA 560 study: {n} runs on {args.jobs} workers in {wall:.1f} s ({n / wall:.2f} runs/s)")
            checks.add("puma_wall_s", f"wall time of a {n}-run PUMA study on {args.jobs} workers", wall, "s")
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
