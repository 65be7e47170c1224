"""Run every speed script (``benchmarks/bench_*.py``) and print one summary table.

Each script runs in its own process with the same interpreter; its last line
``RESULT {json}`` (see ``benchmarks/targets.py``) gives its figures and targets.
The summary lists every figure, its target and whether it is met. Exit status:
0, or 1 with ``--check`` when a target is missed; 2 when a script fails or
prints no ``RESULT`` line (that script's output is shown). ``make speed`` runs
this.

    python benchmarks/run_all.py [--check] [--only SCRIPT ...] [--skip SCRIPT ...] [-- EXTRA ARGS FOR EVERY SCRIPT]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import targets

HERE = Path(__file__).resolve().parent


def scripts(only: list[str] | None = None, skip: list[str] | None = None) -> list[Path]:
    """The speed scripts, in name order (``only``, ``skip``: their stems)."""
    found = sorted(HERE.glob("bench_*.py"))
    for option, names in (("--only", only), ("--skip", skip)):
        unknown = set(names or ()) - {p.stem for p in found}
        if unknown:
            raise SystemExit(f"error: {option} {', '.join(sorted(unknown))}: no such script (have: {', '.join(p.stem for p in found)})")
    if only:
        found = [p for p in found if p.stem in only]
    return [p for p in found if p.stem not in (skip or ())]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1 :]
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="exit with status 1 when a target is missed")
    parser.add_argument("--only", nargs="+", metavar="SCRIPT", help="run only these scripts (e.g. bench_fuzzy)")
    parser.add_argument("--skip", nargs="+", metavar="SCRIPT", help="leave these scripts out (e.g. bench_study, the longest)")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")
    args = parser.parse_args(argv)

    rows: list[tuple[str, ...]] = []
    missed = failed = 0
    for script in scripts(args.only, args.skip):
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script), *extra], capture_output=True, text=True, cwd=HERE.parent)
        wall = time.perf_counter() - start
        doc = targets.parse_result(proc.stdout)
        if not args.quiet or doc is None:
            print(f"== {script.name} ({wall:.0f} s)")
            print("\n".join(line for line in proc.stdout.splitlines() if not line.startswith("RESULT ")))
        if doc is None:
            failed += 1
            print(proc.stderr.rstrip(), file=sys.stderr)
            rows.append((script.stem, f"failed (exit status {proc.returncode}, no RESULT line)", "-", "-", "-"))
            continue
        for f in doc["figures"]:
            value, unit = f["value"], f.get("unit", "")
            met = bool(f["met"])
            missed += not met
            rows.append((script.stem, f["figure"], f"{value:.4g} {unit}".rstrip(), f"{f['op']} {f['target']:g} {unit}".rstrip(), "met" if met else "NOT met"))
    print()
    print(targets.format_table(("script", "figure", "measured", "target", "verdict"), rows))
    total = sum(1 for r in rows if r[-1] in ("met", "NOT met"))
    print(f"\n{total - missed} of {total} targets met" + (f"; {failed} script(s) failed" if failed else ""))
    if failed:
        return 2
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
