"""Command line: ``fuzzy-foaic`` (also ``python -m fuzzy_foaic``).

    fuzzy-foaic [--debug] list
    fuzzy-foaic check STRATEGY [--set KEY=VALUE ...]
    fuzzy-foaic run SCENARIO [--strategy NAME ...] [--out DIR] [--set KEY=VALUE ...] [--rerun FILE.rrd|spawn]
                    [--run-timeout SECONDS]
    fuzzy-foaic bench [SCENARIO ...] [--strategy NAME ...] [--out DIR] [--jobs N] [--set KEY=VALUE ...]
                      [--rerun DIR|spawn] [--run-timeout SECONDS]
    fuzzy-foaic report [--out DIR] [--quick | --reduced] [--jobs N] [--fresh] [--quiet]
    fuzzy-foaic study FILE [--strategy NAME ...] [--executor local|ray] [--address ADDR] [--connect-timeout S]
                      [--jobs N] [--out DIR] [--resume]
    fuzzy-foaic tune --strategy NAME ... --train SET ... --test SET ... --budget N [--objective EXPR] [--seed S] [--out DIR]
    fuzzy-foaic evaluate STRATEGY ... [--protocol NAME] [--builtins] [--baseline DIR] [--executor local|ray] [--out DIR]
    fuzzy-foaic leaderboard DIR [DIR ...] [--out DIR]

Bad input (a malformed scenario, an unknown strategy, a bad option, an unwritable
--out, a folder another bench is writing) prints one line ``error: ...`` and exits
with status 2, before any run starts. A run that fails (diverges, runs away, loses
contact) is kept in the result files; the command then ends with one ``error:`` line
and status 1. SIGINT / SIGTERM stop the command at once, keep the finished runs
(``complete: false``) and exit with 130 / 143. An internal bug is a traceback; ``--debug`` also
prints the traceback behind a one-line error (a plug-in's own, when it fails to import).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import errno
import os
import signal
import sys
import traceback
from pathlib import Path

from . import __version__
from ._options import add_backend_options, backend_option, folder_option, jobs_option, timeout_option
from .bench.results import OutputError, ensure_writable, lock_output, markdown_tables, remove_temporaries
from .bench.runner import (
    BenchError,
    Interrupted,
    default_jobs,
    max_jobs,
    plan,
    resolve_scenario,
    run_bench,
    scenario_names,
    stop_on_signals,
)
from .control.registry import StrategyError, available, resolve
from .report.sizes import add_size_options
from .scenario import ScenarioError, load_scenario, parse_override
from .viz.recording import (
    check_rrd_dir,
    check_rrd_path,
    open_hint,
    spawn_viewer,
    viewer_available,
    write_recording,
)

RUN_OUT = "results/run-{scenario}"
"""``run``'s default ``--out``: a folder of its own per scenario (never the bench's ``results``)."""


def print_columns(rows: list[tuple[str, ...]]) -> None:
    """``rows`` indented two spaces, each column but the last as wide as its widest cell (long
    names keep the columns aligned)."""
    if not rows:
        return
    widths = [max(len(row[j]) for row in rows) for j in range(len(rows[0]) - 1)]
    for row in rows:
        cells = [cell.ljust(w) for cell, w in zip(row, widths)] + [row[-1]]
        print("  " + " ".join(cells).rstrip())


def _list(args: argparse.Namespace) -> int:
    print("strategies:")
    rows = []
    for name in available():
        r = resolve(name)
        title = str(getattr(r.factory, "title", r.name))
        where = getattr(r.factory, "reference", "") if r.source == "builtin" else r.source
        rows.append((r.name, title, str(where)))
    print_columns(rows)
    print("scenarios:")
    print_columns([(rel, load_scenario(resolve_scenario(rel)).description) for rel in scenario_names()])
    from .study.cli import list_studies  # the shipped studies (fuzzy-foaic study FILE)

    list_studies()
    from .tune.cli import list_tuning_sets  # the shipped tuning sets (fuzzy-foaic tune --train/--test)

    list_tuning_sets()
    from .evaluate.cli import list_protocols  # the shipped protocols (fuzzy-foaic evaluate --protocol NAME)

    list_protocols()
    return 0


def _load(names: list[str], sets: list[str]):
    overrides = dict(parse_override(s) for s in sets)
    paths = [resolve_scenario(n) for n in names] if names else [resolve_scenario(n) for n in scenario_names() if "/" not in n]
    scenarios = [load_scenario(p, overrides) for p in paths]
    seen: dict[str, str] = {}
    for sc in scenarios:
        if sc.name in seen:
            raise ScenarioError(
                f"scenario.name = {sc.name!r} in both {seen[sc.name]} and {sc.source}: the tables and recordings "
                "need one name per scenario"
            )
        seen[sc.name] = sc.source
    return scenarios


def _strategies(names: list[str] | None) -> list[str] | None:
    if not names:
        return None
    for n in names:
        resolve(n)  # raises with the known names
    return names


def _recording_target(value: str | None, single_file: bool, names: tuple[str, ...] = ()):
    """Validate ``--rerun`` before any run: a file (run), a folder (bench: the recordings of the
    scenarios ``names`` in it) or ``spawn``."""
    if value is None:
        return None
    if value == "spawn":
        if not viewer_available():
            raise OutputError(
                "--rerun spawn: no Rerun viewer can open here (no display, or no viewer installed with the package); "
                f"use --rerun FILE.rrd and open it with: {open_hint('FILE.rrd')}"
            )
        return "spawn"
    path = Path(value).absolute()  # a plug-in that changes the working directory changes nothing here
    if single_file:
        if path.suffix != ".rrd":
            raise OutputError(f"--rerun {value}: expected a file name ending in .rrd, or spawn")
        return check_rrd_path(path)
    return check_rrd_dir(path, tuple(f"{n}.rrd" for n in names))


class _Recordings:
    """Writes each scenario's recording as soon as its last run finishes, then lets the runs go
    (memory holds at most the scenarios in progress, not the bench)."""

    def __init__(self, target, specs, single_file: bool) -> None:
        self.target, self.single_file = target, single_file
        self.expected = collections.Counter(spec.scenario.name for spec in specs)
        self.pending: dict[str, dict[int, object]] = collections.defaultdict(dict)

    def __call__(self, i: int, result) -> None:
        name = result.spec.scenario.name
        runs = self.pending[name]
        runs[i] = result
        if len(runs) < self.expected[name]:
            return
        ordered = [runs[k] for k in sorted(runs)]
        del self.pending[name]
        if self.target == "spawn":
            spawn_viewer(ordered)
            return
        path = self.target if self.single_file else self.target / f"{name}.rrd"
        if not self.single_file and path.resolve().parent != self.target.resolve():
            raise OutputError(f"--rerun {self.target}: the recording {path} would fall outside the folder")
        try:
            write_recording(path, ordered)
        except OSError as exc:
            raise OutputError(f"--rerun {path}: cannot write the recording ({exc.strerror or exc})") from None
        print(f"wrote {path} (open it with: {open_hint(path)})", flush=True)


def _execute(args: argparse.Namespace, scenario_names_: list[str], jobs: int, single_file: bool) -> int:
    scenarios = _load(scenario_names_, args.set or [])
    strategies = _strategies(args.strategy)
    specs = plan(scenarios, strategies)
    if not specs:
        raise ScenarioError("--strategy: no run matches the scenarios' strategies")
    if args.run_timeout is not None:
        if getattr(args, "engine", "run") == "batch":
            raise ScenarioError("--run-timeout: not with --engine batch (a batch's runs advance together: --engine run)")
        specs = [dataclasses.replace(spec, timeout_s=args.run_timeout) for spec in specs]
    backend = backend_option(args) if hasattr(args, "backend") else "mujoco"
    if args.rerun is not None and getattr(args, "engine", "run") == "batch":
        raise ScenarioError("--engine batch: not with --rerun (recordings capture each run's scene: --engine run)")
    target = _recording_target(args.rerun, single_file, tuple(dict.fromkeys(s.scenario.name for s in specs)))
    out = args.out if args.out is not None else RUN_OUT.format(scenario=scenarios[0].name)
    out_dir = ensure_writable(Path(out).absolute())  # every output path checked, and absolute, before any run
    with lock_output(out_dir):
        records = run_bench(
            specs,
            out_dir,
            jobs,
            progress=sys.stderr.isatty(),
            command=sys.argv,
            on_result=_Recordings(target, specs, single_file) if target is not None else None,
            engine=getattr(args, "engine", "run"),
            backend=backend,
        )
    print(markdown_tables(records))
    print(f"wrote {out_dir / 'results.json'}, {out_dir / 'results.csv'}, {out_dir / 'table.md'}")
    unstable = [r for r in records if not r["metrics"]["stable"]]
    if unstable:
        first = unstable[0]
        more = f" (and {len(unstable) - 1} more, see results.json)" if len(unstable) > 1 else ""
        print(
            f"error: {len(unstable)} of {len(records)} runs failed and stopped early (the result files keep "
            f"them): {first['scenario']}/{first['label']}: {first['stop_reason']}{more}",
            file=sys.stderr,
        )
        return 1
    return 0


def _run(args: argparse.Namespace) -> int:
    return _execute(args, [args.scenario], jobs=1, single_file=True)


def _bench(args: argparse.Namespace) -> int:
    return _execute(args, args.scenarios, jobs=args.jobs, single_file=False)


class _Parser(argparse.ArgumentParser):
    """Usage errors as the one line ``error: ...`` every other bad input gives (exit status 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        text = " ".join(message.split())
        self.exit(2, f"error: {text} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fuzzy-foaic", description="Benchmark of robotic contact-force controllers (Fuzzy-FO-AIC and five others)."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command")

    p_list = sub.add_parser("list", help="list the registered strategies and the scenarios")
    p_list.set_defaults(func=_list)

    from .tune.cli import add_params_option, add_tune_parser  # --params FILE; fuzzy-foaic tune (equal budget)

    def common(p: argparse.ArgumentParser, out_default: str | None, out_help: str) -> None:
        p.add_argument(
            "--strategy",
            action="append",
            metavar="NAME",
            help="run only this strategy (repeatable); without it, every strategy of the scenario runs "
            "(the six built-ins, or a sweep's strategies)",
        )
        p.add_argument("--out", type=folder_option, default=out_default, metavar="DIR", help=out_help)
        p.add_argument(
            "--set", action="append", metavar="KEY=VALUE", help="override a scenario key, e.g. force.profile=sine"
        )
        add_params_option(p)  # --params FILE: tuned values written by `fuzzy-foaic tune`, as --set values
        p.add_argument(
            "--run-timeout",
            type=timeout_option,
            metavar="SECONDS",
            help="stop a run after this much wall-clock time as strategy_error: timeout, the others go on "
            "(off by default; not deterministic: where it stops depends on the machine)",
        )

    p_check = sub.add_parser(
        "check",
        help="check a strategy against the interface (fuzzy_foaic.testing.check_strategy)",
        description="Check a strategy (a name from `fuzzy-foaic list`, an installed plug-in or module:attr): "
        "exit 1 with one line per failure, else a short OK.",
    )
    p_check.add_argument("strategy", help="the strategy: a name or module:attr")
    p_check.add_argument("--set", action="append", metavar="KEY=VALUE", help="a parameter of it, e.g. kp=2e-5")
    p_check.set_defaults(func=_check)

    p_run = sub.add_parser(
        "run",
        help="run one scenario (every strategy unless --strategy is given)",
        description="Run one scenario: every strategy of it (the six built-ins, or a sweep's runs) unless "
        "--strategy names some.",
    )
    p_run.add_argument(
        "scenario",
        help="scenario file, or a name from `fuzzy-foaic list` (onedof-sine, onedof-sine.toml, sweeps/onedof-alpha)",
    )
    common(p_run, None, "folder of the result files (default: results/run-<scenario name>, apart from the bench's)")
    p_run.add_argument(
        "--rerun", metavar="FILE.rrd|spawn", help="save a Rerun recording of the runs, or open a live viewer"
    )
    p_run.set_defaults(func=_run)

    p_bench = sub.add_parser(
        "bench",
        help="run scenarios x strategies and print the comparison tables",
        description="Run scenarios x strategies (every strategy unless --strategy is given) and print one table "
        "per scenario.",
    )
    p_bench.add_argument("scenarios", nargs="*", help="scenario files or names (default: all in scenarios/)")
    common(p_bench, "results", "folder of the result files (default: results); locked while the bench writes it")
    p_bench.add_argument(
        "--jobs", type=jobs_option, default=default_jobs(), help=f"worker processes, 1 to {max_jobs()} (default: cores)"
    )
    p_bench.add_argument(
        "--rerun", metavar="DIR|spawn", help="write one Rerun recording per scenario into DIR, or open a live viewer"
    )
    p_bench.add_argument(
        "--engine",
        choices=("run", "batch"),
        default="run",
        help="run: one run after the other (default); batch: the runs of a plant in lockstep (the same metrics, "
        "docs/batch.md; not with --rerun)",
    )
    add_backend_options(p_bench)
    p_bench.set_defaults(func=_bench)

    p_report = sub.add_parser("report", help="write the paper reproduction report (report/REPORT.md and figures)")
    p_report.add_argument("--out", type=folder_option, default="report", metavar="DIR", help="output folder (default: report)")
    add_size_options(p_report)  # --quick | --reduced
    p_report.add_argument(
        "--jobs", type=jobs_option, default=default_jobs(), help=f"worker processes, 1 to {max_jobs()} (default: cores)"
    )
    p_report.add_argument(
        "--fresh", action="store_true",
        help="recompute every study and tuning (default: reuse those in --out whose inputs and code are unchanged)",
    )  # fmt: skip
    p_report.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_report.set_defaults(func=_report)

    from .study.cli import add_study_parser  # fuzzy-foaic study FILE ... (Monte Carlo / Sobol studies)

    add_params_option(add_study_parser(sub))  # --params FILE for a study too (the tuned values as --set)
    add_tune_parser(sub)
    from .evaluate.cli import add_evaluate_parsers  # fuzzy-foaic evaluate / leaderboard (scorecards)

    add_evaluate_parsers(sub)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    for p in sub.choices.values():  # also after the command: fuzzy-foaic bench ... --debug
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP)
    return parser


DEBUG_HELP = "with an error, also print the traceback behind it (a plug-in's own, when it fails to import)"


def _check(args: argparse.Namespace) -> int:
    from .testing import check_command

    return check_command(args.strategy, args.set or [])


def _report(args: argparse.Namespace) -> int:
    from .report import build_report
    from .report.progress import Progress

    out = ensure_writable(Path(args.out).absolute())
    with lock_output(out):
        try:
            progress = Progress(enabled=not args.quiet)
            path = build_report(out, size=args.size, jobs=args.jobs, fresh=args.fresh, progress=progress)
            progress.finish(path)
        except OSError as exc:
            name = exc.filename
            if name is None or not Path(name).resolve().is_relative_to(out.resolve()):
                raise  # not the report's own output: a bug, shown as one
            raise OutputError(f"--out {out}: cannot write {name} ({exc.strerror or exc})") from None
    print(f"wrote {path}")
    return 0


def _dispatch(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (ScenarioError, StrategyError, OutputError) as exc:
        if getattr(args, "debug", False):
            traceback.print_exception(getattr(exc, "original", exc), file=sys.stderr)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.status
    except OSError as exc:
        if exc.errno != errno.ENAMETOOLONG or exc.filename is None:
            raise
        # a path of the user's the checks did not reach: one line, as every input path error
        name = str(exc.filename)
        shown = name if len(name) <= 80 else name[:77] + "..."
        print(f"error: {shown}: {exc.strerror}", file=sys.stderr)
        return 2


def _kept(exc: BaseException) -> str:
    kept = getattr(exc, "kept", None)
    if kept is None or kept[0] is None:
        return "stopped before any run finished; no result file written"
    out_dir, finished, planned = kept
    return f"{out_dir / 'results.json'} keeps the {finished} of {planned} runs that finished (complete: false)"


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    finally:
        remove_temporaries()  # no temporary file outlives the command, however it ends


def _main(argv: list[str] | None) -> int:
    try:
        with stop_on_signals() as caught:
            try:
                # the entry point blocked them while the modules loaded: one that came meanwhile lands here
                if hasattr(signal, "pthread_sigmask"):
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
                code = _dispatch(argv)
            except KeyboardInterrupt as exc:
                signum = exc.signum if isinstance(exc, Interrupted) else 2
                print(f"interrupted ({signal.Signals(signum).name}): {_kept(exc)}", file=sys.stderr)
                return 128 + signum
            sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
            if caught.fired:
                return 128 + caught.fired[0]
            return code
    except BrokenPipeError:
        # the reader went away (`fuzzy-foaic list | head -1`): stop quietly, as Unix tools do
        _silence_stdout()
        return 141
    except OSError as exc:  # the terminal or file behind standard output failed (a full disk, an I/O error)
        if exc.filename is not None:
            raise  # a file of the command's own: the commands turn those into OutputError; this is a bug
        _silence_stdout()
        print(f"error: cannot write the standard output ({exc.strerror or exc})", file=sys.stderr)
        return 1


def _silence_stdout() -> None:
    """Point standard output at the null device (the interpreter flushes it again at exit)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
