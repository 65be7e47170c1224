"""BLAS threads and the Grunwald-Letnikov bound: the workers' thread limit, measured in one run.

Issue 28: with one OpenBLAS thread team per worker, a 2-worker bench of the GL operator at its
bound (``strategy.fractional.gl_memory = 100000``: two dot products of 100 000 numbers a period)
oversubscribed a 2-core machine (140 s against 2.5 s with ``OPENBLAS_NUM_THREADS=1``), and a
single 600-s run at the bound missed the README's "one run stays under about a minute". The
command now limits the BLAS/OpenMP threads of each of its processes to its share of the cores
before NumPy loads (``fuzzy_foaic/_threads.py``). Every variant runs as the CLI
(``python -m fuzzy_foaic``) in a process of its own, so that the limit is the entry point's:

* ``gl_run_s``: the wall time of ONE run at both bounds (600 s simulated at 4 ms, gl_memory
  100 000; fo-aic on the 1-DOF), with the command's own limit (target <= 60 s);
* ``limited_vs_one``: a 2-worker bench (fo-aic and fo-ic at the GL bound), the command's own
  limit against the same bench with every thread variable set to 1 by hand (the reference,
  in the same run): target <= 1.2 (the limit does what the manual fix does);
* ``gain``: the same bench with the threads left to the libraries (one per core in each
  process, as before) against the command's limit: target >= 1 (the limit never costs).

``--check`` exits 1 when a target is missed (see ``benchmarks/targets.py``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import targets

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from fuzzy_foaic._threads import THREAD_VARIABLES, cores  # noqa: E402  (no NumPy: the CLI's own module)

GL = ["--set", "strategy.fractional.operator=gl", "--set", "strategy.fractional.gl_memory=100000"]


def timed_cli(args: list[str], env_threads: str | None) -> float:
    """Wall time [s] of ``python -m fuzzy_foaic ARGS`` with the thread variables unset (the
    command limits them), or all set to ``env_threads``."""
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    if env_threads is not None:
        env.update(dict.fromkeys(THREAD_VARIABLES, env_threads))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(__file__).resolve().parent.parent), env.get("PYTHONPATH")]))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "fuzzy_foaic", *args], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"error: fuzzy-foaic {' '.join(args)} failed:\n{proc.stderr}")
    return wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=600.0, help="simulated time of the single run [s]")
    parser.add_argument("--bench-duration", type=float, default=5.0, help="simulated time of each bench run [s]")
    parser.add_argument("--repeat", type=int, default=1, help="tries of each bench variant, taken in turn (best)")
    targets.add_arguments(parser, {"gl_run_s": ("<=", 60.0), "limited_vs_one": ("<=", 1.2), "gain": (">=", 1.0)})
    args = parser.parse_args()
    checks = targets.Checks("bench_threads", args)

    def timing(duration: float) -> list[str]:
        return ["--set", f"timing.duration_s={duration:g}", "--set", f"timing.contact_stage_s={min(1.0, duration / 2):g}"]

    with tempfile.TemporaryDirectory() as tmp:
        run = ["run", "onedof-constant", "--strategy", "fo-aic", *GL, *timing(args.duration), "--out", f"{tmp}/run"]
        single = timed_cli(run, None)
        print(f"one GL-bound run of {args.duration:g} s simulated: {single:.2f} s wall")
        bench = ["bench", "onedof-constant", "--strategy", "fo-aic", "--strategy", "fo-ic", "--jobs", "2", *GL,
                 *timing(args.bench_duration), "--out", f"{tmp}/bench"]  # fmt: skip
        best = {"limited": float("inf"), "one": float("inf"), "free": float("inf")}
        for _ in range(args.repeat):
            for name, threads in (("limited", None), ("one", "1"), ("free", str(cores()))):
                best[name] = min(best[name], timed_cli(bench, threads))
        print(f"2-worker GL bench, {args.bench_duration:g} s runs on {cores()} cores: command's limit {best['limited']:.2f} s, "
              f"threads = 1 by hand {best['one']:.2f} s, threads = cores {best['free']:.2f} s")  # fmt: skip
    checks.add("gl_run_s", f"one {args.duration:g}-s GL-bound run, wall", single, "s")
    checks.add("limited_vs_one", "2-worker GL bench: command's limit / threads = 1 by hand", best["limited"] / best["one"], "x")
    checks.add("gain", "2-worker GL bench: threads = cores / command's limit", best["free"] / best["limited"], "x")
    return checks.finish()


if __name__ == "__main__":
    raise SystemExit(main())
