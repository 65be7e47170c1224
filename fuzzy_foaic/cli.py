"""Command line: ``fuzzy-foaic`` (also ``python -m fuzzy_foaic``).

    fuzzy-foaic list
    fuzzy-foaic run SCENARIO [--strategy NAME ...] [--out DIR] [--set KEY=VALUE ...] [--rerun FILE.rrd|spawn]
    fuzzy-foaic bench [SCENARIO ...] [--strategy NAME ...] [--out DIR] [--jobs N] [--set KEY=VALUE ...]
                      [--rerun DIR|spawn]
    fuzzy-foaic report [--out DIR] [--reduced] [--jobs N]

Bad input (a malformed scenario, an unknown strategy, an unwritable --out)
prints one line ``error: ...`` and exits with status 2, before any run starts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .assets import scenarios_dir
from .bench.results import OutputError, ensure_writable, markdown_tables
from .bench.runner import default_jobs, default_scenarios, plan, resolve_scenario, run_bench
from .control.registry import StrategyError, available, resolve
from .scenario import ScenarioError, load_scenario, parse_override
from .viz.recording import (
    check_rrd_dir,
    check_rrd_path,
    spawn_viewer,
    viewer_available,
    write_recording,
)


def _list(args: argparse.Namespace) -> int:
    print("strategies:")
    for name in available():
        r = resolve(name)
        title = getattr(r.factory, "title", r.name)
        where = getattr(r.factory, "reference", "") if r.source == "builtin" else r.source
        print(f"  {r.name:<14} {title:<14} {where}")
    print("scenarios:")
    folder = scenarios_dir()
    files = default_scenarios() + sorted((folder / "sweeps").glob("*.toml"))
    for path in files:
        sc = load_scenario(path)
        rel = path.relative_to(folder)
        print(f"  {str(rel):<28} {sc.description}")
    return 0


def _load(names: list[str], sets: list[str]):
    overrides = dict(parse_override(s) for s in sets)
    paths = [resolve_scenario(n) for n in names] if names else default_scenarios()
    return [load_scenario(p, overrides) for p in paths]


def _strategies(names: list[str] | None) -> list[str] | None:
    if not names:
        return None
    for n in names:
        resolve(n)  # raises with the known names
    return names


def _recording_target(value: str | None, single_file: bool):
    """Validate ``--rerun`` before any run: a file (run), a folder (bench) or ``spawn``."""
    if value is None:
        return None
    if value == "spawn":
        if not viewer_available():
            raise OutputError(
                "--rerun spawn: no Rerun viewer can open here (no display, or no `rerun` binary); "
                "use --rerun FILE.rrd and open it with `rerun FILE.rrd`"
            )
        return "spawn"
    path = Path(value)
    if single_file:
        if path.suffix != ".rrd":
            raise OutputError(f"--rerun {value}: expected a file name ending in .rrd, or spawn")
        return check_rrd_path(path)
    return check_rrd_dir(path)


def _execute(args: argparse.Namespace, scenario_names: list[str], jobs: int, single_file: bool) -> int:
    scenarios = _load(scenario_names, args.set or [])
    strategies = _strategies(args.strategy)
    specs = plan(scenarios, strategies)
    if not specs:
        raise ScenarioError("--strategy: no run matches the scenarios' strategies")
    target = _recording_target(args.rerun, single_file)
    out_dir = ensure_writable(Path(args.out))
    results: dict[int, object] = {}
    records = run_bench(
        specs,
        out_dir,
        jobs,
        progress=sys.stderr.isatty(),
        command=sys.argv,
        on_result=(lambda i, r: results.__setitem__(i, r)) if target is not None else None,
    )
    if target is not None:
        _write_recordings(target, [results[i] for i in sorted(results)], single_file)
    print(markdown_tables(records))
    print(f"wrote {out_dir / 'results.json'}, {out_dir / 'results.csv'}, {out_dir / 'table.md'}")
    unstable = [r for r in records if not r["metrics"]["stable"]]
    if unstable:
        first = unstable[0]
        more = f" (and {len(unstable) - 1} more, see results.json)" if len(unstable) > 1 else ""
        print(
            f"error: {len(unstable)} of {len(records)} runs diverged and stopped early (the result files keep "
            f"them): {first['scenario']}/{first['label']}: {first['stop_reason']}{more}",
            file=sys.stderr,
        )
        return 1
    return 0


def _write_recordings(target, results: list, single_file: bool) -> None:
    by_scenario: dict[str, list] = {}
    for r in results:
        by_scenario.setdefault(r.spec.scenario.name, []).append(r)
    for name, runs in by_scenario.items():
        if target == "spawn":
            spawn_viewer(runs)
            continue
        path = target if single_file else target / f"{name}.rrd"
        write_recording(path, runs)
        print(f"wrote {path} (open it with: rerun {path})")


def _run(args: argparse.Namespace) -> int:
    return _execute(args, [args.scenario], jobs=1, single_file=True)


def _bench(args: argparse.Namespace) -> int:
    return _execute(args, args.scenarios, jobs=args.jobs, single_file=False)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--jobs = {text!r}: expected a whole number >= 1")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzy-foaic", description="Benchmark of robotic contact-force controllers (Fuzzy-FO-AIC and five others)."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command")

    p_list = sub.add_parser("list", help="list the registered strategies and the scenarios")
    p_list.set_defaults(func=_list)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--strategy", action="append", metavar="NAME", help="run only this strategy (repeatable)")
        p.add_argument("--out", default="results", metavar="DIR", help="folder of the result files (default: results)")
        p.add_argument(
            "--set", action="append", metavar="KEY=VALUE", help="override a scenario key, e.g. force.profile=sine"
        )

    p_run = sub.add_parser("run", help="run one scenario")
    p_run.add_argument("scenario", help="scenario file, or a name in scenarios/")
    common(p_run)
    p_run.add_argument(
        "--rerun", metavar="FILE.rrd|spawn", help="save a Rerun recording of the runs, or open a live viewer"
    )
    p_run.set_defaults(func=_run)

    p_bench = sub.add_parser("bench", help="run scenarios x strategies and print the comparison tables")
    p_bench.add_argument("scenarios", nargs="*", help="scenario files or names (default: all in scenarios/)")
    common(p_bench)
    p_bench.add_argument("--jobs", type=_positive_int, default=default_jobs(), help="worker processes (default: cores)")
    p_bench.add_argument(
        "--rerun", metavar="DIR|spawn", help="write one Rerun recording per scenario into DIR, or open a live viewer"
    )
    p_bench.set_defaults(func=_bench)

    p_report = sub.add_parser("report", help="write the paper reproduction report (report/REPORT.md and figures)")
    p_report.add_argument("--out", default="report", metavar="DIR", help="output folder (default: report)")
    p_report.add_argument("--reduced", action="store_true", help="short runs: a quick smoke test of the pipeline")
    p_report.add_argument("--jobs", type=_positive_int, default=default_jobs(), help="worker processes (default: cores)")
    p_report.set_defaults(func=_report)
    return parser


def _report(args: argparse.Namespace) -> int:
    from .report import build_report

    out = ensure_writable(Path(args.out))
    path = build_report(out, reduced=args.reduced, jobs=args.jobs)
    print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (ScenarioError, StrategyError, OutputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: the result files hold the runs that finished", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
